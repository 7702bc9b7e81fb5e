// Built-in topics and type-lookup readers (dds_dynamic.h). Sample values are
// decoded by walking the topic descriptor's serializer ops (dds_opcodes.h),
// which give every field's offset and C layout, alongside the complete XTypes
// TypeObject, which gives the field and enum literal names.
#include "workers/dds/dds_dynamic.h"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_xqos.h>
// after ddsi_xqos.h, which it needs
#include <dds/ddsi/ddsi_typelib.h>
#include <dds/ddsi/ddsi_xt_impl.h>
#include <dds/ddsi/ddsi_xt_typeinfo.h>
#include <dds/ddsrt/heap.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace tom::dds {

namespace {

using Json = nlohmann::ordered_json;

int32_t check(int32_t rc, const std::string& call) {
  if (rc < 0) throw Error(call, rc);
  return rc;
}

dds_duration_t to_dds(Duration d) {
  if (d == kInfinite) return DDS_INFINITY;
  return d.count() < 0 ? 0 : static_cast<dds_duration_t>(d.count());
}

std::string hex_guid(const dds_guid_t& g) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (unsigned char c : g.v) {
    s += digits[c >> 4];
    s += digits[c & 15];
  }
  return s;
}

std::string printable(const unsigned char* p, size_t n) {
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    if (p[i] >= 32 && p[i] < 127) {
      s += static_cast<char>(p[i]);
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", p[i]);
      s += b;
    }
  }
  return s;
}

std::string qos_prop(const dds_qos_t* q, const char* name) {
  char* v = nullptr;
  if (!q || !dds_qget_prop(q, name, &v) || !v) return {};
  std::string s(v);
  dds_free(v);
  return s;
}

EndpointQos endpoint_qos(const dds_qos_t* q) {
  EndpointQos e;
  if (!q) return e;
  dds_reliability_kind_t rk;
  dds_duration_t blocking;
  if (dds_qget_reliability(q, &rk, &blocking)) e.reliable = rk == DDS_RELIABILITY_RELIABLE;
  dds_durability_kind_t dk;
  if (dds_qget_durability(q, &dk)) {
    switch (dk) {
      case DDS_DURABILITY_VOLATILE:
        e.durability = EndpointQos::Durability::kVolatile;
        break;
      case DDS_DURABILITY_TRANSIENT_LOCAL:
        e.durability = EndpointQos::Durability::kTransientLocal;
        break;
      case DDS_DURABILITY_TRANSIENT:
        e.durability = EndpointQos::Durability::kTransient;
        break;
      case DDS_DURABILITY_PERSISTENT:
        e.durability = EndpointQos::Durability::kPersistent;
        break;
    }
  }
  dds_history_kind_t hk;
  int32_t depth = 1;
  if (dds_qget_history(q, &hk, &depth)) {
    e.keep_all = hk == DDS_HISTORY_KEEP_ALL;
    e.depth = depth;
  }
  dds_liveliness_kind_t lk;
  dds_duration_t lease = DDS_INFINITY;
  if (dds_qget_liveliness(q, &lk, &lease)) {
    e.liveliness = lk == DDS_LIVELINESS_AUTOMATIC ? EndpointQos::Liveliness::kAutomatic
                   : lk == DDS_LIVELINESS_MANUAL_BY_PARTICIPANT
                       ? EndpointQos::Liveliness::kManualByParticipant
                       : EndpointQos::Liveliness::kManualByTopic;
    e.lease = lease == DDS_INFINITY ? kInfinite : Duration(lease);
  }
  uint32_t n = 0;
  char** ps = nullptr;
  if (dds_qget_partition(q, &n, &ps)) {
    for (uint32_t i = 0; i < n; ++i) {
      e.partitions.emplace_back(ps[i] ? ps[i] : "");
      dds_free(ps[i]);
    }
    dds_free(ps);
  }
  dds_ownership_kind_t ok;
  if (dds_qget_ownership(q, &ok)) e.exclusive_ownership = ok == DDS_OWNERSHIP_EXCLUSIVE;
  dds_data_representation_id_t* reps = nullptr;
  if (dds_qget_data_representation(q, &n, &reps)) {
    for (uint32_t i = 0; i < n; ++i) e.data_representation.push_back(reps[i]);
    dds_free(reps);
  }
  return e;
}

// ---------------------------------------------------------------------------
// Names from the complete TypeObject

// What the TypeObject says about one type: member names (structs), literal
// names (enums), the element shape (collections).
struct Shape {
  enum class Kind { kPlain, kStruct, kEnum, kCollection, kUnion };
  Kind kind = Kind::kPlain;
  std::vector<std::string> names;
  std::vector<std::shared_ptr<Shape>> members;
  std::shared_ptr<Shape> base;  // struct inheritance
  std::map<int32_t, std::string> literals;
  std::shared_ptr<Shape> element;
};

class ShapeBuilder {
 public:
  ShapeBuilder(Handle participant, Duration timeout) : pp_(participant), timeout_(timeout) {}

  std::shared_ptr<Shape> of(const DDS_XTypes_TypeIdentifier& id) {
    switch (id._d) {
      case DDS_XTypes_TI_PLAIN_SEQUENCE_SMALL:
        return collection(id._u.seq_sdefn.element_identifier);
      case DDS_XTypes_TI_PLAIN_SEQUENCE_LARGE:
        return collection(id._u.seq_ldefn.element_identifier);
      case DDS_XTypes_TI_PLAIN_ARRAY_SMALL:
        return collection(id._u.array_sdefn.element_identifier);
      case DDS_XTypes_TI_PLAIN_ARRAY_LARGE:
        return collection(id._u.array_ldefn.element_identifier);
      case DDS_XTypes_EK_COMPLETE:
        return named(id);
      default:
        return std::make_shared<Shape>();
    }
  }

 private:
  std::shared_ptr<Shape> collection(const DDS_XTypes_TypeIdentifier* elem) {
    auto s = std::make_shared<Shape>();
    s->kind = Shape::Kind::kCollection;
    s->element = elem ? of(*elem) : std::make_shared<Shape>();
    return s;
  }

  std::shared_ptr<Shape> named(const DDS_XTypes_TypeIdentifier& id) {
    const std::string key(reinterpret_cast<const char*>(id._u.equivalence_hash),
                          sizeof id._u.equivalence_hash);
    if (auto it = cache_.find(key); it != cache_.end()) return it->second;
    auto s = std::make_shared<Shape>();
    cache_[key] = s;  // before recursing: recursive types end here
    dds_typeobj_t* obj = nullptr;
    const dds_return_t rc =
        dds_get_typeobj(pp_, reinterpret_cast<const dds_typeid_t*>(&id), to_dds(timeout_), &obj);
    if (rc != DDS_RETCODE_OK || !obj) return s;  // names unknown: fields print as field<i>
    const DDS_XTypes_TypeObject& to = obj->x;
    if (to._d == DDS_XTypes_EK_COMPLETE) {
      const DDS_XTypes_CompleteTypeObject& c = to._u.complete;
      switch (c._d) {
        case DDS_XTypes_TK_STRUCTURE: {
          const auto& st = c._u.struct_type;
          s->kind = Shape::Kind::kStruct;
          if (st.header.base_type._d != DDS_XTypes_TK_NONE) s->base = of(st.header.base_type);
          for (uint32_t i = 0; i < st.member_seq._length; ++i) {
            const auto& m = st.member_seq._buffer[i];
            s->names.emplace_back(m.detail.name);
            s->members.push_back(of(m.common.member_type_id));
          }
          break;
        }
        case DDS_XTypes_TK_ENUM: {
          const auto& en = c._u.enumerated_type;
          s->kind = Shape::Kind::kEnum;
          for (uint32_t i = 0; i < en.literal_seq._length; ++i)
            s->literals[en.literal_seq._buffer[i].common.value] =
                en.literal_seq._buffer[i].detail.name;
          break;
        }
        case DDS_XTypes_TK_ALIAS: {
          auto target = of(c._u.alias_type.body.common.related_type);
          *s = *target;
          break;
        }
        case DDS_XTypes_TK_SEQUENCE:
          s->kind = Shape::Kind::kCollection;
          s->element = of(c._u.sequence_type.element.common.type);
          break;
        case DDS_XTypes_TK_ARRAY:
          s->kind = Shape::Kind::kCollection;
          s->element = of(c._u.array_type.element.common.type);
          break;
        case DDS_XTypes_TK_UNION:
          s->kind = Shape::Kind::kUnion;
          break;
        default:
          break;
      }
    }
    dds_free_typeobj(obj);
    return s;
  }

  Handle pp_;
  Duration timeout_;
  std::map<std::string, std::shared_ptr<Shape>> cache_;
};

// ---------------------------------------------------------------------------
// Values from the serializer ops

class Decoder {
 public:
  explicit Decoder(std::size_t max_elements) : max_(max_elements) {}

  // The members of a struct at `base` described by ops up to their RTS.
  Json object(const uint32_t* ops, const char* base, const Shape* shape) const {
    Json obj = Json::object();
    std::size_t index = 0;
    members(ops, base, shape, obj, index);
    return obj;
  }

 private:
  static std::string member_name(const Shape* s, std::size_t i) {
    if (s && i < s->names.size()) return s->names[i];
    return "field" + std::to_string(i);
  }
  static const Shape* member_shape(const Shape* s, std::size_t i) {
    return s && i < s->members.size() ? s->members[i].get() : nullptr;
  }
  static const Shape* element_shape(const Shape* s) { return s ? s->element.get() : nullptr; }

  void members(const uint32_t* ops, const char* base, const Shape* shape, Json& obj,
               std::size_t& index) const {
    for (const uint32_t* op = ops;;) {
      const uint32_t insn = *op;
      switch (DDS_OP(insn)) {
        case DDS_OP_RTS:
          return;
        case DDS_OP_DLC:
          ++op;
          break;
        case DDS_OP_JSR:
          members(op + DDS_OP_JUMP(insn), base, shape, obj, index);
          ++op;
          break;
        case DDS_OP_ADR: {
          if (DDS_OP_TYPE(insn) == DDS_OP_VAL_EXT && (DDS_OP_FLAGS(insn) & DDS_OP_FLAG_BASE)) {
            // The base type's members come first, in the same object.
            std::size_t base_index = 0;
            members(op + DDS_OP_JUMP(op[2]), base + op[1], shape ? shape->base.get() : nullptr, obj,
                    base_index);
            op += next(op, 3);
            break;
          }
          std::size_t len = 0;
          Json v = value(op, base, member_shape(shape, index), &len);
          obj[member_name(shape, index)] = std::move(v);
          ++index;
          op += len;
          break;
        }
        case DDS_OP_PLC:
        case DDS_OP_PLM:
          throw std::runtime_error("mutable (parameter-list) types are not supported");
        default:
          throw std::runtime_error("unexpected serializer op in topic descriptor");
      }
    }
  }

  // Length of an op with a [next-insn, elem-insn] word at op[at], or `fallback`.
  static std::size_t next(const uint32_t* op, std::size_t at_least) {
    const uint32_t n = DDS_OP_ADR_JMP(op[at_least - 1]);
    return n ? n : at_least;
  }

  static std::size_t simple_size(enum dds_stream_typecode t, uint32_t insn) {
    switch (t) {
      case DDS_OP_VAL_1BY:
      case DDS_OP_VAL_BLN:
        return 1;
      case DDS_OP_VAL_2BY:
        return 2;
      case DDS_OP_VAL_4BY:
        return 4;
      case DDS_OP_VAL_8BY:
        return 8;
      case DDS_OP_VAL_STR:
        return sizeof(char*);
      case DDS_OP_VAL_ENU:
      case DDS_OP_VAL_BMK:
        return DDS_OP_TYPE_SZ(insn);
      default:
        return 0;
    }
  }

  static Json number(double d) {
    if (!std::isfinite(d)) return nullptr;
    return d;
  }

  // A value of simple type t (flags from insn) at p.
  static Json simple(enum dds_stream_typecode t, uint32_t insn, const char* p, const Shape* s) {
    const uint32_t f = DDS_OP_FLAGS(insn);
    const bool sgn = f & DDS_OP_FLAG_SGN;
    switch (t) {
      case DDS_OP_VAL_1BY: {
        if (sgn) return static_cast<int>(*reinterpret_cast<const int8_t*>(p));
        return static_cast<unsigned>(*reinterpret_cast<const uint8_t*>(p));
      }
      case DDS_OP_VAL_2BY: {
        int16_t v;
        std::memcpy(&v, p, 2);
        if (sgn) return v;
        return static_cast<uint16_t>(v);
      }
      case DDS_OP_VAL_4BY: {
        if (f & DDS_OP_FLAG_FP) {
          float v;
          std::memcpy(&v, p, 4);
          return number(v);
        }
        int32_t v;
        std::memcpy(&v, p, 4);
        if (sgn) return v;
        return static_cast<uint32_t>(v);
      }
      case DDS_OP_VAL_8BY: {
        if (f & DDS_OP_FLAG_FP) {
          double v;
          std::memcpy(&v, p, 8);
          return number(v);
        }
        int64_t v;
        std::memcpy(&v, p, 8);
        if (sgn) return v;
        return static_cast<uint64_t>(v);
      }
      case DDS_OP_VAL_BLN:
        return *reinterpret_cast<const bool*>(p);
      case DDS_OP_VAL_STR: {
        const char* str = *reinterpret_cast<const char* const*>(p);
        if (!str) return (f & DDS_OP_FLAG_OPT) ? Json(nullptr) : Json("");
        return std::string(str);
      }
      case DDS_OP_VAL_ENU:
      case DDS_OP_VAL_BMK: {
        uint64_t v = 0;
        switch (DDS_OP_TYPE_SZ(insn)) {
          case 1:
            v = *reinterpret_cast<const uint8_t*>(p);
            break;
          case 2:
            v = *reinterpret_cast<const uint16_t*>(p);
            break;
          case 4:
            v = *reinterpret_cast<const uint32_t*>(p);
            break;
          default:
            std::memcpy(&v, p, 8);
            break;
        }
        if (t == DDS_OP_VAL_ENU && s && s->kind == Shape::Kind::kEnum) {
          auto it = s->literals.find(static_cast<int32_t>(v));
          if (it != s->literals.end()) return it->second;
        }
        return v;
      }
      default:
        return nullptr;
    }
  }

  // Elements [0, n) of a collection whose elements start at p.
  Json elements(uint32_t n, const std::function<Json(uint32_t)>& at) const {
    Json arr = Json::array();
    const uint32_t shown = max_ && n > max_ ? static_cast<uint32_t>(max_) : n;
    for (uint32_t i = 0; i < shown; ++i) arr.push_back(at(i));
    if (shown < n) arr.push_back("...(+" + std::to_string(n - shown) + " more)");
    return arr;
  }

  // The element of a complex collection: a struct's members, or the one ADR
  // op (at offset 0) of a nested collection or union.
  Json complex_element(enum dds_stream_typecode sub, const uint32_t* elem_ops, const char* p,
                       const Shape* s) const {
    if (sub == DDS_OP_VAL_STU) return object(elem_ops, p, s);
    std::size_t len = 0;
    return value(elem_ops, p, s, &len);
  }

  // Words of an op of simple type t (0: not a simple type, the op says).
  static std::size_t simple_op_len(enum dds_stream_typecode t) {
    switch (t) {
      case DDS_OP_VAL_1BY:
      case DDS_OP_VAL_2BY:
      case DDS_OP_VAL_4BY:
      case DDS_OP_VAL_8BY:
      case DDS_OP_VAL_BLN:
      case DDS_OP_VAL_STR:
        return 2;
      case DDS_OP_VAL_ENU:
      case DDS_OP_VAL_BST:
        return 3;
      case DDS_OP_VAL_BMK:
        return 4;
      default:
        return 0;
    }
  }

  // Elements [0, n) at buf of the SEQ/BSQ/ARR op: bounded strings, simple
  // values, or complex elements of size op[size_at] whose ops op[jump_at]
  // points to.
  Json collection_items(const uint32_t* op, const char* buf, uint32_t n, std::size_t size_at,
                        std::size_t jump_at, const Shape* s) const {
    const uint32_t insn = op[0];
    const enum dds_stream_typecode sub = DDS_OP_SUBTYPE(insn);
    const Shape* es = element_shape(s);
    if (sub == DDS_OP_VAL_BST) {
      const uint32_t size = op[size_at];
      return elements(n, [&](uint32_t i) {
        const char* e = buf + std::size_t{i} * size;
        return Json(std::string(e, strnlen(e, size)));
      });
    }
    if (const std::size_t size = simple_size(sub, insn)) {
      return elements(
          n, [&](uint32_t i) { return simple(sub, insn, buf + std::size_t{i} * size, es); });
    }
    const uint32_t size = op[size_at];
    const uint32_t* eops = op + DDS_OP_JUMP(op[jump_at]);
    return elements(
        n, [&](uint32_t i) { return complex_element(sub, eops, buf + std::size_t{i} * size, es); });
  }

  Json value(const uint32_t* op, const char* base, const Shape* s, std::size_t* len) const {
    const uint32_t insn = op[0];
    const enum dds_stream_typecode t = DDS_OP_TYPE(insn);
    const char* p = base + op[1];
    const bool external = DDS_OP_TYPE_FLAGS(insn) & DDS_OP_FLAG_EXT;
    if (const std::size_t words = simple_op_len(t)) *len = words;
    if (external && t != DDS_OP_VAL_EXT && t != DDS_OP_VAL_STR) {
      p = *reinterpret_cast<const char* const*>(p);  // optional: absent is null
      if (!p) {
        if (t == DDS_OP_VAL_SEQ || t == DDS_OP_VAL_BSQ || t == DDS_OP_VAL_ARR ||
            t == DDS_OP_VAL_UNI)
          *len = collection_len(op);
        return nullptr;
      }
    }
    switch (t) {
      case DDS_OP_VAL_1BY:
      case DDS_OP_VAL_2BY:
      case DDS_OP_VAL_4BY:
      case DDS_OP_VAL_8BY:
      case DDS_OP_VAL_BLN:
      case DDS_OP_VAL_STR:
      case DDS_OP_VAL_ENU:
      case DDS_OP_VAL_BMK:
        return simple(t, insn, p, s);
      case DDS_OP_VAL_BST:
        return std::string(p, strnlen(p, op[2]));
      case DDS_OP_VAL_SEQ:
      case DDS_OP_VAL_BSQ: {
        *len = collection_len(op);
        const auto* seq = reinterpret_cast<const dds_sequence_t*>(p);
        const char* buf = reinterpret_cast<const char*>(seq->_buffer);
        if (!buf) return Json::array();
        const std::size_t x = t == DDS_OP_VAL_BSQ ? 1 : 0;  // a BSQ has its bound first
        return collection_items(op, buf, seq->_length, 2 + x, 3 + x, s);
      }
      case DDS_OP_VAL_ARR:
        *len = collection_len(op);
        return collection_items(op, p, op[2], 4, 3, s);
      case DDS_OP_VAL_UNI: {
        *len = collection_len(op);
        // Only the discriminator is decoded (no tomsweep type has a union).
        const enum dds_stream_typecode sub = DDS_OP_SUBTYPE(insn);
        Json u = Json::object();
        u["_d"] = simple(sub, sub == DDS_OP_VAL_ENU ? insn : 0, p, nullptr);
        u["_u"] = "(union value not decoded)";
        return u;
      }
      case DDS_OP_VAL_EXT: {
        *len = next(op, 3);
        if (external) {
          p = *reinterpret_cast<const char* const*>(p);
          if (!p) return nullptr;
        }
        return object(op + DDS_OP_JUMP(op[2]), p, s);
      }
      default:
        throw std::runtime_error("unsupported member type in topic descriptor");
    }
  }

  // Number of words of a SEQ/BSQ/ARR/UNI op.
  static std::size_t collection_len(const uint32_t* op) {
    const uint32_t insn = op[0];
    const enum dds_stream_typecode t = DDS_OP_TYPE(insn);
    const enum dds_stream_typecode sub = DDS_OP_SUBTYPE(insn);
    const std::size_t x = t == DDS_OP_VAL_BSQ ? 1 : 0;
    if (t == DDS_OP_VAL_UNI) return next(op, 4);
    if (t == DDS_OP_VAL_ARR) {
      switch (sub) {
        case DDS_OP_VAL_ENU:
          return 4;
        case DDS_OP_VAL_BMK:
        case DDS_OP_VAL_BST:
          return 5;
        default:
          return simple_size(sub, insn) ? 3 : next(op, 4);
      }
    }
    switch (sub) {
      case DDS_OP_VAL_ENU:
      case DDS_OP_VAL_BST:
        return 3 + x;
      case DDS_OP_VAL_BMK:
        return 4 + x;
      default:
        return simple_size(sub, insn) ? 2 + x : next(op, 4 + x);
    }
  }

  std::size_t max_;
};

// Whether any key member (at any nesting) is a string or a sequence: then
// the serialized key has no fixed size.
bool has_variable_key(const uint32_t* ops, int depth = 0) {
  if (depth > 16) return true;
  for (const uint32_t* op = ops;;) {
    const uint32_t insn = *op;
    switch (DDS_OP(insn)) {
      case DDS_OP_RTS:
        return false;
      case DDS_OP_DLC:
        ++op;
        continue;
      case DDS_OP_JSR:
        if (has_variable_key(op + DDS_OP_JUMP(insn), depth + 1)) return true;
        ++op;
        continue;
      case DDS_OP_ADR:
        break;
      default:
        return true;  // mutable types: be safe
    }
    const enum dds_stream_typecode t = DDS_OP_TYPE(insn);
    const bool key = DDS_OP_FLAGS(insn) & DDS_OP_FLAG_KEY;
    if (t == DDS_OP_VAL_EXT) {
      if (key && has_variable_key(op + DDS_OP_JUMP(op[2]), depth + 1)) return true;
      const uint32_t n = DDS_OP_ADR_JMP(op[2]);
      op += n ? n : 3;
      continue;
    }
    if (key &&
        (t == DDS_OP_VAL_STR || t == DDS_OP_VAL_BST || t == DDS_OP_VAL_SEQ || t == DDS_OP_VAL_BSQ))
      return true;
    if (key && t == DDS_OP_VAL_ARR) {
      const enum dds_stream_typecode sub = DDS_OP_SUBTYPE(insn);
      if (sub == DDS_OP_VAL_STR || sub == DDS_OP_VAL_BST) return true;
    }
    // Skip the op: the same lengths as Decoder uses.
    switch (t) {
      case DDS_OP_VAL_ENU:
      case DDS_OP_VAL_BST:
        op += 3;
        break;
      case DDS_OP_VAL_BMK:
        op += 4;
        break;
      case DDS_OP_VAL_SEQ:
      case DDS_OP_VAL_BSQ:
      case DDS_OP_VAL_ARR:
      case DDS_OP_VAL_UNI: {
        // Reuse the decoder's rules through a tiny local copy.
        const enum dds_stream_typecode sub = DDS_OP_SUBTYPE(insn);
        const std::size_t x = t == DDS_OP_VAL_BSQ ? 1 : 0;
        const bool simple_sub = sub == DDS_OP_VAL_1BY || sub == DDS_OP_VAL_2BY ||
                                sub == DDS_OP_VAL_4BY || sub == DDS_OP_VAL_8BY ||
                                sub == DDS_OP_VAL_BLN || sub == DDS_OP_VAL_STR;
        auto jump = [&](std::size_t at_least) {
          const uint32_t n = DDS_OP_ADR_JMP(op[at_least - 1]);
          return n ? n : at_least;
        };
        if (t == DDS_OP_VAL_UNI) {
          op += jump(4);
        } else if (t == DDS_OP_VAL_ARR) {
          op += sub == DDS_OP_VAL_ENU                              ? 4
                : (sub == DDS_OP_VAL_BMK || sub == DDS_OP_VAL_BST) ? 5
                : simple_sub                                       ? 3
                                                                   : jump(4);
        } else {
          op += sub == DDS_OP_VAL_ENU || sub == DDS_OP_VAL_BST ? 3 + x
                : sub == DDS_OP_VAL_BMK                        ? 4 + x
                : simple_sub                                   ? 2 + x
                                                               : jump(4 + x);
        }
        break;
      }
      default:
        op += 2;
        break;
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------
// QoS names

std::string reliability_name(const EndpointQos& q) {
  return q.reliable ? "reliable" : "best-effort";
}

std::string durability_name(const EndpointQos& q) {
  switch (q.durability) {
    case EndpointQos::Durability::kVolatile:
      return "volatile";
    case EndpointQos::Durability::kTransientLocal:
      return "transient-local";
    case EndpointQos::Durability::kTransient:
      return "transient";
    case EndpointQos::Durability::kPersistent:
      return "persistent";
  }
  return "?";
}

std::string history_name(const EndpointQos& q) {
  return q.keep_all ? "keep-all" : "keep-last " + std::to_string(q.depth);
}

std::string liveliness_name(const EndpointQos& q) {
  std::string s = q.liveliness == EndpointQos::Liveliness::kAutomatic ? "automatic"
                  : q.liveliness == EndpointQos::Liveliness::kManualByParticipant
                      ? "manual-by-participant"
                      : "manual-by-topic";
  if (q.lease == kInfinite) return s + " inf";
  char b[32];
  std::snprintf(b, sizeof b, " %gs", std::chrono::duration<double>(q.lease).count());
  return s + b;
}

std::string partition_name(const EndpointQos& q) {
  std::string s;
  for (const auto& p : q.partitions) s += (s.empty() ? "" : ",") + p;
  return s;
}

// ---------------------------------------------------------------------------
// Discovery

struct Discovery::Impl {
  Handle pp = 0;
  dds_guid_t own{};
  Handle rd_participant = 0, rd_publication = 0, rd_subscription = 0;
  Handle waitset = 0;
  std::map<std::string, ParticipantInfo> participants;
  std::map<std::string, EndpointInfo> endpoints;

  ~Impl() {
    for (Handle h : {waitset, rd_subscription, rd_publication, rd_participant})
      if (h > 0) dds_delete(h);
  }

  bool take_participants() {
    bool changed = false;
    void* buf[64] = {nullptr};
    dds_sample_info_t info[64];
    for (;;) {
      const int32_t n =
          check(dds_take(rd_participant, buf, info, 64, 64), "dds_take(DCPSParticipant)");
      for (int32_t i = 0; i < n; ++i) {
        const auto* s = static_cast<const dds_builtintopic_participant_t*>(buf[i]);
        const std::string guid = hex_guid(s->key);
        if (info[i].instance_state != DDS_IST_ALIVE) {
          changed |= participants.erase(guid) > 0;
          continue;
        }
        if (!info[i].valid_data) continue;
        ParticipantInfo p;
        p.guid = guid;
        p.local = std::memcmp(s->key.v, own.v, sizeof own.v) == 0;
        char* name = nullptr;
        if (s->qos && dds_qget_entity_name(s->qos, &name) && name) {
          p.name = name;
          dds_free(name);
        }
        p.host = qos_prop(s->qos, "__Hostname");
        p.process = qos_prop(s->qos, "__ProcessName");
        p.pid = qos_prop(s->qos, "__Pid");
        void* ud = nullptr;
        size_t sz = 0;
        if (s->qos && dds_qget_userdata(s->qos, &ud, &sz) && ud) {
          p.user_data = printable(static_cast<const unsigned char*>(ud), sz);
          dds_free(ud);
        }
        changed |= participants.count(guid) == 0;
        participants[guid] = std::move(p);
      }
      if (n > 0) dds_return_loan(rd_participant, buf, n);
      if (n < 64) return changed;
    }
  }

  bool take_endpoints(Handle rd, bool writer) {
    bool changed = false;
    void* buf[64] = {nullptr};
    dds_sample_info_t info[64];
    for (;;) {
      const int32_t n = check(dds_take(rd, buf, info, 64, 64), "dds_take(DCPSPublication)");
      for (int32_t i = 0; i < n; ++i) {
        const auto* s = static_cast<const dds_builtintopic_endpoint_t*>(buf[i]);
        const std::string guid = hex_guid(s->key);
        if (info[i].instance_state != DDS_IST_ALIVE) {
          changed |= endpoints.erase(guid) > 0;
          continue;
        }
        if (!info[i].valid_data) continue;
        EndpointInfo e;
        e.guid = guid;
        e.participant_guid = hex_guid(s->participant_key);
        e.writer = writer;
        e.topic = s->topic_name ? s->topic_name : "";
        e.type = s->type_name ? s->type_name : "";
        e.qos = endpoint_qos(s->qos);
        const dds_typeinfo_t* ti = nullptr;
        e.has_type_info = dds_builtintopic_get_endpoint_type_info(
                              const_cast<dds_builtintopic_endpoint_t*>(s), &ti) == DDS_RETCODE_OK &&
                          ti;
        e.local = std::memcmp(s->participant_key.v, own.v, sizeof own.v) == 0;
        changed |= endpoints.count(guid) == 0;
        endpoints[guid] = std::move(e);
      }
      if (n > 0) dds_return_loan(rd, buf, n);
      if (n < 64) return changed;
    }
  }
};

Discovery::Discovery(const Participant& p) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.pp = p.handle();
  check(dds_get_guid(d.pp, &d.own), "dds_get_guid");
  d.rd_participant =
      check(dds_create_reader(d.pp, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr),
            "dds_create_reader(DCPSParticipant)");
  d.rd_publication =
      check(dds_create_reader(d.pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
            "dds_create_reader(DCPSPublication)");
  d.rd_subscription =
      check(dds_create_reader(d.pp, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
            "dds_create_reader(DCPSSubscription)");
  d.waitset = check(dds_create_waitset(d.pp), "dds_create_waitset");
  for (Handle rd : {d.rd_participant, d.rd_publication, d.rd_subscription}) {
    const Handle rc =
        check(dds_create_readcondition(rd, DDS_ANY_STATE), "dds_create_readcondition");
    check(dds_waitset_attach(d.waitset, rc, 0), "dds_waitset_attach");
  }
}

Discovery::~Discovery() = default;

bool Discovery::update() {
  bool changed = impl_->take_participants();
  changed |= impl_->take_endpoints(impl_->rd_publication, true);
  changed |= impl_->take_endpoints(impl_->rd_subscription, false);
  return changed;
}

bool Discovery::wait(Duration timeout) const {
  dds_attach_t x = 0;
  return check(dds_waitset_wait(impl_->waitset, &x, 1, to_dds(timeout)), "dds_waitset_wait") > 0;
}

std::vector<ParticipantInfo> Discovery::participants() const {
  std::vector<ParticipantInfo> out;
  for (const auto& [g, p] : impl_->participants) out.push_back(p);
  return out;
}

std::vector<EndpointInfo> Discovery::endpoints() const {
  std::vector<EndpointInfo> out;
  for (const auto& [g, e] : impl_->endpoints) out.push_back(e);
  return out;
}

std::vector<EndpointInfo> Discovery::writers_of(const std::string& topic) const {
  std::vector<EndpointInfo> out;
  for (const auto& [g, e] : impl_->endpoints)
    if (e.writer && e.topic == topic) out.push_back(e);
  return out;
}

// ---------------------------------------------------------------------------
// DynamicReader

struct DynamicReader::Impl {
  Handle pp = 0;
  Handle topic = 0, reader = 0, waitset = 0;
  dds_topic_descriptor_t* descriptor = nullptr;
  std::shared_ptr<Shape> shape;
  std::string type_name;
  EndpointQos qos;
  DynamicReaderOptions options;

  ~Impl() {
    for (Handle h : {waitset, reader, topic})
      if (h > 0) dds_delete(h);
    if (descriptor) dds_delete_topic_descriptor(descriptor);
  }
};

namespace {

// The XTypes type information one of `writers` sent with its discovery data
// (read from a private DCPSPublication reader: the loaned sample owns it), as
// a copy the caller frees with ddsi_typeinfo_fini and ddsrt_free; sets
// *type_name. Throws Error if no writer sent any.
ddsi_typeinfo_t* writers_type_info(Handle pp, const std::vector<EndpointInfo>& writers,
                                   const std::string& where, std::string* type_name) {
  const Handle rd =
      check(dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
            "dds_create_reader(DCPSPublication)" + where);
  std::set<std::string> guids;
  for (const auto& w : writers) guids.insert(w.guid);
  ddsi_typeinfo_t* typeinfo = nullptr;
  void* buf[64] = {nullptr};
  dds_sample_info_t info[64];
  const int32_t n = dds_read(rd, buf, info, 64, 64);
  for (int32_t i = 0; i < n && !typeinfo; ++i) {
    if (!info[i].valid_data) continue;
    const auto* s = static_cast<const dds_builtintopic_endpoint_t*>(buf[i]);
    if (!guids.count(hex_guid(s->key))) continue;
    const dds_typeinfo_t* ti = nullptr;
    if (dds_builtintopic_get_endpoint_type_info(const_cast<dds_builtintopic_endpoint_t*>(s), &ti) ==
            DDS_RETCODE_OK &&
        ti) {
      typeinfo = ddsi_typeinfo_dup(ti);
      *type_name = s->type_name ? s->type_name : "";
    }
  }
  if (n > 0) dds_return_loan(rd, buf, n);
  dds_delete(rd);
  if (!typeinfo)
    throw Error("dds_builtintopic_get_endpoint_type_info" + where +
                    " (no writer sent XTypes type information)",
                DDS_RETCODE_PRECONDITION_NOT_MET);
  return typeinfo;
}

// A reader QoS every one of `writers` matches; transient-local only if they
// all keep history and `history` asks for it.
EndpointQos matching_qos(const std::vector<EndpointInfo>& writers, bool history) {
  EndpointQos q;
  q.reliable = std::all_of(writers.begin(), writers.end(),
                           [](const EndpointInfo& w) { return w.qos.reliable; });
  const bool durable = std::all_of(writers.begin(), writers.end(), [](const EndpointInfo& w) {
    return w.qos.durability != EndpointQos::Durability::kVolatile;
  });
  q.durability = durable && history ? EndpointQos::Durability::kTransientLocal
                                    : EndpointQos::Durability::kVolatile;
  q.keep_all = true;
  q.lease = kInfinite;
  q.exclusive_ownership = writers.front().qos.exclusive_ownership;
  std::set<std::string> parts;
  for (const auto& w : writers) {
    if (w.qos.partitions.empty()) parts.insert("");
    for (const auto& part : w.qos.partitions) parts.insert(part);
  }
  if (!(parts.size() == 1 && parts.count(""))) q.partitions.assign(parts.begin(), parts.end());
  q.data_representation = {DDS_DATA_REPRESENTATION_XCDR1, DDS_DATA_REPRESENTATION_XCDR2};
  return q;
}

// `q` as Cyclone's QoS; the caller deletes it with dds_delete_qos.
dds_qos_t* native_qos(const EndpointQos& q) {
  dds_qos_t* native = dds_create_qos();
  if (q.reliable)
    dds_qset_reliability(native, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  else
    dds_qset_reliability(native, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(native, q.durability == EndpointQos::Durability::kTransientLocal
                                  ? DDS_DURABILITY_TRANSIENT_LOCAL
                                  : DDS_DURABILITY_VOLATILE);
  dds_qset_history(native, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_liveliness(native, DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
  dds_qset_ownership(native,
                     q.exclusive_ownership ? DDS_OWNERSHIP_EXCLUSIVE : DDS_OWNERSHIP_SHARED);
  if (!q.partitions.empty()) {
    std::vector<const char*> ps;
    for (const auto& part : q.partitions) ps.push_back(part.c_str());
    dds_qset_partition(native, static_cast<uint32_t>(ps.size()), ps.data());
  }
  const dds_data_representation_id_t reps[2] = {DDS_DATA_REPRESENTATION_XCDR1,
                                                DDS_DATA_REPRESENTATION_XCDR2};
  dds_qset_data_representation(native, 2, reps);
  return native;
}

}  // namespace

DynamicReader::DynamicReader(const Participant& p, const std::string& topic,
                             const std::vector<EndpointInfo>& writers, Duration timeout,
                             const DynamicReaderOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.pp = p.handle();
  d.options = options;
  if (writers.empty()) throw std::invalid_argument("DynamicReader: no writer of " + topic);
  const std::string where = " [" + topic + "]";
  ddsi_typeinfo_t* typeinfo = writers_type_info(d.pp, writers, where, &d.type_name);
  const dds_return_t rc = dds_create_topic_descriptor(DDS_FIND_SCOPE_GLOBAL, d.pp, typeinfo,
                                                      to_dds(timeout), &d.descriptor);
  if (rc != DDS_RETCODE_OK) {
    ddsi_typeinfo_fini(typeinfo);
    ddsrt_free(typeinfo);
    throw Error("dds_create_topic_descriptor" + where, rc);
  }
  // Cyclone 0.10.2 marks the looked-up descriptor of a type with a string
  // key as having a fixed-size (<= 16 byte) key; the first sample then makes
  // dds_stream_extract_key_from_data write a string into a 16-byte key
  // buffer and the process aborts in realloc(). The key is not fixed when it
  // holds a string or sequence: clear the flags then.
  if (!options.keep_fixed_key_flag && has_variable_key(d.descriptor->m_ops))
    // The descriptor is Cyclone's heap copy, ours until dds_delete_topic_descriptor.
    const_cast<uint32_t&>(d.descriptor->m_flagset) &=
        ~(DDS_TOPIC_FIXED_KEY | DDS_TOPIC_FIXED_KEY_XCDR2);

  ShapeBuilder names(d.pp, timeout);
  d.shape = names.of(
      *reinterpret_cast<const DDS_XTypes_TypeIdentifier*>(ddsi_typeinfo_complete_typeid(typeinfo)));
  ddsi_typeinfo_fini(typeinfo);
  ddsrt_free(typeinfo);

  d.qos = matching_qos(writers, options.history);
  dds_qos_t* native = native_qos(d.qos);
  d.topic = dds_create_topic(d.pp, d.descriptor, topic.c_str(), nullptr, nullptr);
  if (d.topic < 0) {
    dds_delete_qos(native);
    throw Error("dds_create_topic" + where, d.topic);
  }
  d.reader = dds_create_reader(d.pp, d.topic, native, nullptr);
  dds_delete_qos(native);
  check(d.reader, "dds_create_reader" + where);
  d.waitset = check(dds_create_waitset(d.pp), "dds_create_waitset" + where);
  const Handle cond =
      check(dds_create_readcondition(d.reader, DDS_ANY_STATE), "dds_create_readcondition" + where);
  check(dds_waitset_attach(d.waitset, cond, 0), "dds_waitset_attach" + where);
}

DynamicReader::~DynamicReader() = default;

bool DynamicReader::wait_for_data(Duration timeout) const {
  dds_attach_t x = 0;
  return check(dds_waitset_wait(impl_->waitset, &x, 1, to_dds(timeout)), "dds_waitset_wait") > 0;
}

std::vector<std::string> DynamicReader::take_json(std::size_t max) {
  const Impl& d = *impl_;
  std::vector<std::string> out;
  std::vector<void*> buf(max, nullptr);
  std::vector<dds_sample_info_t> info(max);
  const uint32_t m = static_cast<uint32_t>(max);
  const int32_t n = check(dds_take(d.reader, buf.data(), info.data(), max, m), "dds_take");
  const Decoder decoder(d.options.max_elements);
  try {
    for (int32_t i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      out.push_back(
          decoder.object(d.descriptor->m_ops, static_cast<const char*>(buf[i]), d.shape.get())
              .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
    }
  } catch (...) {
    if (n > 0) dds_return_loan(d.reader, buf.data(), n);
    throw;
  }
  if (n > 0) dds_return_loan(d.reader, buf.data(), n);
  return out;
}

const std::string& DynamicReader::type_name() const {
  return impl_->type_name;
}

const EndpointQos& DynamicReader::qos() const {
  return impl_->qos;
}

uint32_t DynamicReader::matched_writers() const {
  dds_subscription_matched_status_t st{};
  check(dds_get_subscription_matched_status(impl_->reader, &st),
        "dds_get_subscription_matched_status");
  return st.current_count;
}

}  // namespace tom::dds

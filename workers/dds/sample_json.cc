// Samples as JSON from the serializer ops (sample_json.h).
#include "workers/dds/sample_json.h"

#include <dds/dds.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace tom::dds {

namespace {

using Json = nlohmann::ordered_json;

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

  // A 4- or 8-byte value at p: floating point, signed or unsigned by `flags`.
  template <typename Float, typename Signed, typename Unsigned>
  static Json wide(const char* p, uint32_t flags) {
    static_assert(sizeof(Float) == sizeof(Signed) && sizeof(Signed) == sizeof(Unsigned));
    if (flags & DDS_OP_FLAG_FP) {
      Float v;
      std::memcpy(&v, p, sizeof v);
      return number(v);
    }
    Signed v;
    std::memcpy(&v, p, sizeof v);
    if (flags & DDS_OP_FLAG_SGN) return v;
    return static_cast<Unsigned>(v);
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
      case DDS_OP_VAL_4BY:
        return wide<float, int32_t, uint32_t>(p, f);
      case DDS_OP_VAL_8BY:
        return wide<double, int64_t, uint64_t>(p, f);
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

bool variable_key(const uint32_t* ops, int depth) {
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
        if (variable_key(op + DDS_OP_JUMP(insn), depth + 1)) return true;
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
      if (key && variable_key(op + DDS_OP_JUMP(op[2]), depth + 1)) return true;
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

std::string sample_json(const uint32_t* ops, const void* sample, const Shape* shape,
                        std::size_t max_elements) {
  return Decoder(max_elements)
      .object(ops, static_cast<const char*>(sample), shape)
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

bool has_variable_key(const uint32_t* ops) {
  return variable_key(ops, 0);
}

}  // namespace tom::dds

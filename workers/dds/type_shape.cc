// Shapes from complete TypeObjects (type_shape.h).
//
// Why the internal header: in Cyclone DDS 0.10.2 (the Debian 12 package) the
// public dds.h declares dds_typeinfo_t, dds_typeid_t and dds_typeobj_t only as
// opaque structs; the TypeObject with the member and literal names is their
// member `x`, defined in dds/ddsi/ddsi_xt_impl.h. Keep that include here and
// check this file first when Cyclone is upgraded.
#include "workers/dds/type_shape.h"

#include <dds/ddsi/ddsi_xqos.h>
// after ddsi_xqos.h, which it needs
#include <dds/ddsi/ddsi_typelib.h>
#include <dds/ddsi/ddsi_xt_impl.h>
#include <dds/ddsi/ddsi_xt_typeinfo.h>

#include "workers/dds/c_api.h"

namespace tom::dds {

namespace {

using capi::to_dds;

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

}  // namespace

std::shared_ptr<Shape> complete_shape(Handle participant, const dds_typeinfo_t* typeinfo,
                                      Duration timeout) {
  ShapeBuilder names(participant, timeout);
  return names.of(ddsi_typeinfo_complete_typeid(typeinfo)->x);
}

}  // namespace tom::dds

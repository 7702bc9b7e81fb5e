// Private to tom_dds: the names a complete XTypes TypeObject gives a type
// (struct members, enum literals, collection elements), for the sample
// decoder of sample_json.h. The one file of tomsweep that includes Cyclone's
// internal ddsi_xt_impl.h (see type_shape.cc).
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "workers/dds/dds.h"

namespace tom::dds {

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

// The shape of the complete type `typeinfo` names, looked up on `participant`
// within `timeout` per type (its nested types included). A type whose
// TypeObject does not arrive in time is a plain Shape: its fields then print
// as field<i>. Returns a fresh tree; `typeinfo` stays the caller's.
std::shared_ptr<Shape> complete_shape(Handle participant, const dds_typeinfo_t* typeinfo,
                                      Duration timeout);

}  // namespace tom::dds

// Private to tom_dds: one sample of a type learnt at run time as JSON, by
// walking the topic descriptor's serializer ops (dds_opcodes.h), which give
// every field's offset and C layout; the names come from a Shape
// (type_shape.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "workers/dds/type_shape.h"

namespace tom::dds {

// The struct at `sample` described by `ops` (a descriptor's m_ops) as one line
// of JSON; collections show at most `max_elements` items and then a
// "...(+N more)" item. `shape` may be null (fields print as field<i>). Throws
// std::runtime_error for mutable types and ops it does not know.
std::string sample_json(const uint32_t* ops, const void* sample, const Shape* shape,
                        std::size_t max_elements);

// Whether any key member (at any nesting) is a string or a sequence: then
// the serialized key has no fixed size.
bool has_variable_key(const uint32_t* ops);

}  // namespace tom::dds

// Private to tom_dds (include it only from workers/dds/*.cc): the small
// conversions every file of this layer needs between the C API and dds.h.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <string>

#include "workers/dds/dds.h"

namespace tom::dds::capi {

// Returns rc; throws Error(call, rc) if rc is a DDS error code.
int32_t check(int32_t rc, const std::string& call);

// `d` as a DDS duration: kInfinite is DDS_INFINITY, a negative one 0.
dds_duration_t to_dds(Duration d);

// The 16 bytes of `g` (a participant's or an endpoint's GUID).
Guid to_guid(const dds_guid_t& g);

// 32 lowercase hex digits, the same as to_hex(to_guid(g)).
std::string to_hex(const dds_guid_t& g);

}  // namespace tom::dds::capi

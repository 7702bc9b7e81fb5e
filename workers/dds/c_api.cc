// The shared conversions of the DDS layer (c_api.h).
#include "workers/dds/c_api.h"

#include <algorithm>

namespace tom::dds::capi {

static_assert(sizeof(dds_guid_t{}.v) == std::tuple_size_v<Guid>, "a GUID is 16 bytes");

int32_t check(int32_t rc, const std::string& call) {
  if (rc < 0) throw Error(call, rc);
  return rc;
}

dds_duration_t to_dds(Duration d) {
  if (d == kInfinite) return DDS_INFINITY;
  return d.count() < 0 ? 0 : static_cast<dds_duration_t>(d.count());
}

Guid to_guid(const dds_guid_t& g) {
  Guid out{};
  std::copy(std::begin(g.v), std::end(g.v), out.begin());
  return out;
}

std::string to_hex(const dds_guid_t& g) {
  return dds::to_hex(to_guid(g));
}

}  // namespace tom::dds::capi

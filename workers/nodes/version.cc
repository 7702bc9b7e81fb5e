#include "workers/nodes/version.h"

#include "tom_build_id.h"

namespace tom::workers {

const char* version() {
  return "tomsweep 0.1.0 (" TOM_BUILD_COMMIT ")";
}

}  // namespace tom::workers

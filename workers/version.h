// The version string of this tomsweep build: `tomsweep --version` prints it
// and every worker announces it in tomsweep/Worker.version.
#pragma once

namespace tom::workers {

inline constexpr const char* kVersion = "tomsweep 0.1.0";

}  // namespace tom::workers

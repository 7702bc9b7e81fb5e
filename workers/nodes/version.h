// The version of this tomsweep build: `tomsweep --version` prints it, every
// worker announces it in tomsweep/Worker.version, and every trainer result
// carries it, so a result names the build that made it.
#pragma once

namespace tom::workers {

// "tomsweep 0.1.0 (1785727abcde)": the release and the commit the build came
// from (`git describe --dirty`; "unknown" outside a git checkout). Static
// storage; thread-safe.
const char* version();

}  // namespace tom::workers

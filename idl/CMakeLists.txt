# The DDS types of tomsweep, compiled from IDL by Cyclone's idlc.
# idlc_generate makes an INTERFACE target whose sources would be compiled again
# into every consumer; tom_idl compiles the generated C once instead and exports
# its directory, so `#include "tomsweep.h"` works for whoever links tom_idl.
find_package(CycloneDDS REQUIRED)

idlc_generate(TARGET tom_idl_generated
  FILES ${CMAKE_CURRENT_SOURCE_DIR}/tomsweep.idl
  DEFAULT_EXTENSIBILITY final)

add_library(tom_idl STATIC ${CMAKE_CURRENT_BINARY_DIR}/tomsweep.c)
target_include_directories(tom_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(tom_idl PUBLIC CycloneDDS::ddsc)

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
# The generated C needs Cyclone's headers only (no dds_* call): ddsc itself is
# linked by tom_dds alone.
get_target_property(TOM_DDSC_INCLUDES CycloneDDS::ddsc INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(tom_idl SYSTEM PUBLIC ${TOM_DDSC_INCLUDES})

# The DDS layers and the tomsweep CLI, one target per folder, in dependency
# order: dds <- protocol <- nodes <- cli (tomsweep).
find_package(CycloneDDS REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# Thin RAII over Cyclone DDS's C API: the only code that calls dds_*, and the
# only target that links ddsc (privately: its headers do not include the C API).
file(GLOB TOM_DDS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dds/*.cc)
add_library(tom_dds ${TOM_DDS_SOURCES})
target_include_directories(tom_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_dds
  PUBLIC tom_base
  PRIVATE CycloneDDS::ddsc tom_warnings nlohmann_json::nlohmann_json)

# tomsweep's messages, topics, QoS and sender checks.
file(GLOB TOM_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/protocol/*.cc)
add_library(tom_protocol ${TOM_PROTOCOL_SOURCES})
target_include_directories(tom_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_protocol
  PUBLIC tom_dds tom_idl tom_campaign
  PRIVATE tom_warnings OpenSSL::Crypto)

# The coordinator and worker processes, job bodies, outbox, dataset cache.
# The commit of the build, in every version string (nodes/version.h): a
# header rewritten only when `git describe` changes.
set(TOM_BUILD_ID_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_target(tom_build_id
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}
          -DOUT=${TOM_BUILD_ID_DIR}/tom_build_id.h -P ${CMAKE_CURRENT_SOURCE_DIR}/nodes/build_id.cmake
  BYPRODUCTS ${TOM_BUILD_ID_DIR}/tom_build_id.h
  COMMENT "tomsweep build id")
file(GLOB TOM_NODES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*.cc)
add_library(tom_nodes ${TOM_NODES_SOURCES})
target_include_directories(tom_nodes PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(tom_nodes PRIVATE ${TOM_BUILD_ID_DIR})
add_dependencies(tom_nodes tom_build_id)
target_link_libraries(tom_nodes
  PUBLIC tom_protocol tom_dispatch tom_ledger tom_analysis tom_adaptive tom_sps spdlog::spdlog
  PRIVATE tom_warnings)

# The tomsweep CLI: one file per command, progress, signals, the dashboard.
file(GLOB TOM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/cli/dashboard/*.cc)
list(REMOVE_ITEM TOM_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
# The dashboard's page is cli/dashboard/page.html, compiled in as bytes.
set(TOM_PAGE_HTML ${CMAKE_CURRENT_SOURCE_DIR}/cli/dashboard/page.html)
set(TOM_PAGE_CC ${TOM_BUILD_ID_DIR}/dashboard_page.cc)
add_custom_command(OUTPUT ${TOM_PAGE_CC}
  COMMAND ${CMAKE_COMMAND} -DIN=${TOM_PAGE_HTML} -DOUT=${TOM_PAGE_CC}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/dashboard/embed_page.cmake
  DEPENDS ${TOM_PAGE_HTML} ${CMAKE_CURRENT_SOURCE_DIR}/cli/dashboard/embed_page.cmake
  COMMENT "tomsweep dashboard page")
add_library(tom_cli ${TOM_CLI_SOURCES} ${TOM_PAGE_CC})
target_include_directories(tom_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_cli
  PUBLIC tom_nodes CLI11::CLI11 spdlog::spdlog
  PRIVATE tom_warnings OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json PkgConfig::CPPHTTPLIB)

add_executable(tomsweep cli/main.cc)
target_link_libraries(tomsweep PRIVATE tom_cli tom_warnings)
# Where the README, the tests and the docs have always found it.
set_target_properties(tomsweep PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# Everything above, for the tests and benchmarks of workers/.
add_library(tom_workers INTERFACE)
target_link_libraries(tom_workers INTERFACE tom_cli tom_nodes tom_protocol tom_dds)

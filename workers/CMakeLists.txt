# The DDS layer, the planner and trainer workers, and the tomsweep CLI.
# Every workers/*.cc except main.cc goes into tom_workers.
file(GLOB TOM_WORKERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM TOM_WORKERS_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
add_library(tom_workers ${TOM_WORKERS_SOURCES})
target_include_directories(tom_workers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_workers
  PUBLIC tom_sim CLI11::CLI11 spdlog::spdlog
  PRIVATE tom_warnings OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
foreach(lib tom_sps tom_coordinator tom_idl)
  if(TARGET ${lib})
    target_link_libraries(tom_workers PUBLIC ${lib})
  endif()
endforeach()
# The dashboard's HTTP server: Debian's libcpp-httplib-dev (deploy/setup.sh).
# senders.cc reads certificates and CRLs (the coordinator's peers/).
find_package(OpenSSL REQUIRED)
target_link_libraries(tom_workers PRIVATE OpenSSL::Crypto)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(tom_workers PRIVATE PkgConfig::CPPHTTPLIB)
if(TARGET tom_idl)
  find_package(CycloneDDS REQUIRED)
  target_link_libraries(tom_workers PUBLIC CycloneDDS::ddsc)
endif()

# The commit of the build, in every version string (workers/version.h): a
# header rewritten only when `git describe` changes.
set(TOM_BUILD_ID_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_target(tom_build_id
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}
          -DOUT=${TOM_BUILD_ID_DIR}/tom_build_id.h -P ${CMAKE_CURRENT_SOURCE_DIR}/build_id.cmake
  BYPRODUCTS ${TOM_BUILD_ID_DIR}/tom_build_id.h
  COMMENT "tomsweep build id")
add_dependencies(tom_workers tom_build_id)
target_include_directories(tom_workers PRIVATE ${TOM_BUILD_ID_DIR})

add_executable(tomsweep main.cc)
target_link_libraries(tomsweep PRIVATE tom_workers tom_warnings)

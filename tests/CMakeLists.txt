# One test program per library: tests/<lib>/*_test.cc. Each file is one unit.
# gtest_discover_tests registers every TEST with CTest, labelled with its
# library, so `ctest -L <lib>` picks one library. Slow tests (tens of seconds:
# network namespaces, DDS Security) have suite names starting with `Slow`;
# they run in CI, and `ctest -E '^Slow'` skips them locally.
set(TOM_TEST_LIBS
  sim tom_sim
  sps tom_sps
  coordinator tom_coordinator
  workers tom_workers)
list(LENGTH TOM_TEST_LIBS n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 2)
  math(EXPR j "${i} + 1")
  list(GET TOM_TEST_LIBS ${i} dir)
  list(GET TOM_TEST_LIBS ${j} lib)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  if(sources AND TARGET ${lib})
    add_executable(${dir}_tests ${sources})
    target_link_libraries(${dir}_tests PRIVATE ${lib} tom_warnings GTest::gtest GTest::gtest_main)
    target_compile_definitions(${dir}_tests PRIVATE
      TOM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      TOM_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${dir}_tests
      PROPERTIES LABELS ${dir}
      DISCOVERY_TIMEOUT 60)
  endif()
endforeach()

# The ledger tests read the ledger file's schema and query plans directly.
if(TARGET coordinator_tests)
  find_package(SQLite3 REQUIRED)
  target_link_libraries(coordinator_tests PRIVATE SQLite::SQLite3)
endif()

# End-to-end tests of workers/ run these programs.
if(TARGET workers_tests)
  # The dashboard test talks HTTP with cpp-httplib's client.
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  target_link_libraries(workers_tests PRIVATE PkgConfig::CPPHTTPLIB)
  add_dependencies(workers_tests tomsweep)
  if(TARGET tomsweep_c_reader)
    add_dependencies(workers_tests tomsweep_c_reader)
  endif()
endif()

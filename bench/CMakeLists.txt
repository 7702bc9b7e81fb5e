# Google Benchmark programs: bench/<lib>_*_bench.cc links tom_<lib>.
# Numbers are recorded in docs/performance.md; no test depends on timing.
file(GLOB TOM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${TOM_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX MATCH "^[a-z]+" prefix ${name})
  if(prefix STREQUAL "coord")
    set(prefix coordinator)
  endif()
  if(TARGET tom_${prefix})
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE tom_${prefix} tom_warnings benchmark::benchmark)
    target_compile_definitions(${name} PRIVATE TOM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                               TOM_BINARY_DIR="${PROJECT_BINARY_DIR}")
    if(prefix STREQUAL "workers")
      find_package(SQLite3 REQUIRED)
      target_link_libraries(${name} PRIVATE SQLite::SQLite3)
    endif()
  endif()
endforeach()

# Not a benchmark itself: writes the epochs `tomsweep train` feeds its network
# for the PyTorch loop in sps_reference.py (docs/performance.md).
add_executable(sps_epoch_dump sps_epoch_dump.cc)
target_link_libraries(sps_epoch_dump PRIVATE tom_sps tom_warnings)

# Not a benchmark either: what an observer of the window gets from the actor's
# motion in each phase (docs/fidelity.md, "The later phase").
add_executable(sps_motion_observer sps_motion_observer.cc)
target_link_libraries(sps_motion_observer PRIVATE tom_sps tom_warnings)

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
  endif()
endforeach()

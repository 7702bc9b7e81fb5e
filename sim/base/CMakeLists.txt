# tom_base: what every layer shares: the error types, the seeded RNG (header
# only) and the one atomic file write (files.cc).
add_library(tom_base ${CMAKE_CURRENT_SOURCE_DIR}/files.cc)
target_include_directories(tom_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_base PRIVATE tom_warnings)

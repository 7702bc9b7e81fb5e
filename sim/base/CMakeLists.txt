# tom_base: what every layer shares (error types, the seeded RNG). Header-only.
add_library(tom_base INTERFACE)
target_include_directories(tom_base INTERFACE ${PROJECT_SOURCE_DIR})

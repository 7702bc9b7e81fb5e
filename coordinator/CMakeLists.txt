# Campaign spec, jobs, ledger, statistics, tables, plots, report.
find_package(SQLite3 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Boost 1.74 REQUIRED)
file(GLOB TOM_COORD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(tom_coordinator ${TOM_COORD_SOURCES})
target_include_directories(tom_coordinator PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_coordinator
  PUBLIC tom_sim tom_sps_settings nlohmann_json::nlohmann_json
  PRIVATE tom_warnings SQLite::SQLite3 tomlplusplus::tomlplusplus Boost::headers spdlog::spdlog)

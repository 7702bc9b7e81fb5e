# The coordinator's DDS-free layers, one target per folder, in dependency
# order: campaign <- ledger <- analysis <- dispatch, analysis <- adaptive.
find_package(SQLite3 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Boost 1.74 REQUIRED)

# Campaign spec, job descriptors and ids, the expansion into jobs.
file(GLOB TOM_CAMPAIGN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/campaign/*.cc)
add_library(tom_campaign ${TOM_CAMPAIGN_SOURCES})
target_include_directories(tom_campaign PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_campaign
  PUBLIC tom_sim tom_sps_settings nlohmann_json::nlohmann_json
  PRIVATE tom_warnings tomlplusplus::tomlplusplus)

# The SQLite ledger and the results log.
file(GLOB TOM_LEDGER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ledger/*.cc)
add_library(tom_ledger ${TOM_LEDGER_SOURCES})
target_include_directories(tom_ledger PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_ledger
  PUBLIC tom_campaign
  PRIVATE tom_warnings SQLite::SQLite3)

# Statistics, tables, plots, the report and the ideal-observer bounds.
file(GLOB TOM_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/*.cc)
add_library(tom_analysis ${TOM_ANALYSIS_SOURCES})
target_include_directories(tom_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_analysis
  PUBLIC tom_ledger tom_campaign
  PRIVATE tom_warnings Boost::headers)

# The rules: leases, retries, what runs next.
add_library(tom_dispatch ${CMAKE_CURRENT_SOURCE_DIR}/dispatch.cc)
target_include_directories(tom_dispatch PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_dispatch
  PUBLIC tom_ledger tom_analysis
  PRIVATE tom_warnings)

# Adaptive campaigns: learning-rate halving, sequential seeds, the plan.
file(GLOB TOM_ADAPTIVE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/adaptive/*.cc)
add_library(tom_adaptive ${TOM_ADAPTIVE_SOURCES})
target_include_directories(tom_adaptive PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_adaptive
  PUBLIC tom_analysis tom_campaign
  PRIVATE tom_warnings Boost::headers)

# Everything above, for the tests and benchmarks of coordinator/.
add_library(tom_coordinator INTERFACE)
target_link_libraries(tom_coordinator INTERFACE tom_campaign tom_ledger tom_analysis tom_dispatch
  tom_adaptive)

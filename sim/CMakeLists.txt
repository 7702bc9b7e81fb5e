add_subdirectory(base)

file(GLOB TOM_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(tom_sim ${TOM_SIM_SOURCES})
target_include_directories(tom_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_sim
  PUBLIC tom_base Eigen3::Eigen
  PRIVATE tom_warnings OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)

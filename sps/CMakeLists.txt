# tom_sps: encoding, the SPS network (LibTorch), training and evaluation.
# The public header sps/api.h is torch-free; ${TORCH_LIBRARIES} are PUBLIC
# link items only because a static tom_sps needs them at the final link.
#
# tom_sps_settings: TrainSettings, its settings table and JSON (sps/settings.cc),
# without LibTorch, so that the coordinator's campaign check can use it.
add_library(tom_sps_settings ${CMAKE_CURRENT_SOURCE_DIR}/settings.cc)
target_include_directories(tom_sps_settings PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_sps_settings
  PUBLIC tom_sim nlohmann_json::nlohmann_json
  PRIVATE tom_warnings)

find_package(Torch REQUIRED)
file(GLOB TOM_SPS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM TOM_SPS_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/settings.cc)
add_library(tom_sps ${TOM_SPS_SOURCES})
target_include_directories(tom_sps PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tom_sps
  PUBLIC tom_sps_settings tom_sim nlohmann_json::nlohmann_json ${TORCH_LIBRARIES}
  PRIVATE tom_warnings)
# Torch's headers trip our warnings; mark them as system headers.
target_include_directories(tom_sps SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
# Torch's imported targets are directory-scoped; tom_workers and the tests
# link tom_sps from other directories, so make them visible everywhere.
get_property(_tom_torch_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t ${_tom_torch_targets})
  get_target_property(_global ${_t} IMPORTED_GLOBAL)
  if(NOT _global)
    set_target_properties(${_t} PROPERTIES IMPORTED_GLOBAL TRUE)
  endif()
endforeach()

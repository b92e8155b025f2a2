# The C++ runtime, split by what each part needs (one include directory,
# include/dag; details in dag::internal):
#   dag_core      model interface, registry, interpreter, eval JSON    C++17 only
#   dag_geometry  pinhole camera, mesh and OBJ, surface points         + Eigen
#   dag_ceres     cost functions, ModelEvaluationCache                 + Ceres
#   dag_vision    renderer, visibility                                 + OpenCV
#   dag_runtime   all four (dag/dag.h)
# Each is also dagc::core, dagc::geometry, ... (the names find_package(dagc)
# gives another project).
# The packages are found by the top-level CMakeLists.txt.

# dag_add_runtime_library(<name> <sources>...): one part, dagc::<name without
# dag_>, its headers from include/dag.
function(dag_add_runtime_library name)
  add_library(${name} STATIC ${ARGN})
  string(REGEX REPLACE "^dag_" "" export_name ${name})
  add_library(dagc::${export_name} ALIAS ${name})
  set_target_properties(${name} PROPERTIES
    EXPORT_NAME ${export_name}
    POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${name}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_compile_features(${name} PUBLIC cxx_std_17)
  target_link_libraries(${name} PRIVATE $<BUILD_INTERFACE:dag_warnings>)
endfunction()

dag_add_runtime_library(dag_core
  src/model.cc
  src/registry.cc
  src/ir_parse.cc
  src/dag_evaluator.cc
  src/interpreted_model.cc
  src/eval_json.cc
  src/number.cc
  src/command_line.cc
  src/output_file.cc
)
# --version of every program: the project's (pyproject.toml's) version.
set_source_files_properties(src/command_line.cc PROPERTIES
  COMPILE_DEFINITIONS DAG_VERSION="${PROJECT_VERSION}")
# Header-only and used by the .cc files alone: nothing for users to find.
target_link_libraries(dag_core PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
# The Python package's build (python/) needs the core alone.
if(DAG_CORE_ONLY)
  return()
endif()

dag_add_runtime_library(dag_geometry
  src/camera.cc
  src/mesh.cc
)
target_link_libraries(dag_geometry PUBLIC dag_core Eigen3::Eigen)

dag_add_runtime_library(dag_ceres
  src/ceres_model.cc
)
target_link_libraries(dag_ceres PUBLIC dag_core dag_geometry Ceres::ceres)

dag_add_runtime_library(dag_vision
  src/render.cc
  src/visibility.cc
)
target_link_libraries(dag_vision PUBLIC dag_geometry opencv_core
                      PRIVATE opencv_imgproc)

add_library(dag_runtime INTERFACE)
add_library(dagc::runtime ALIAS dag_runtime)
set_target_properties(dag_runtime PROPERTIES EXPORT_NAME runtime)
target_link_libraries(dag_runtime INTERFACE dag_core dag_geometry dag_ceres dag_vision)

# dag_add_registered_models(<target> MODELS ...): generated models a program can pick
# by name.
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/DagRegisteredModels.cmake)

# dag_glove: the CyberGlove driver (libserial), the simulated unit, calibration
# and drawing of the hand (the glove-* programs in apps/).
add_subdirectory(src/glove)

# dag_runtime: the C++ library generated models and the apps stand on.
# Public headers under include/dag (umbrella: dag/dag.h), details in dag::internal.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3.2 REQUIRED)

add_library(dag_runtime
  src/model.cc
  src/registry.cc
  src/ir_parse.cc
  src/dag_evaluator.cc
  src/interpreted_model.cc
  src/eval_json.cc
  src/camera.cc
  src/mesh.cc
  src/render.cc
  src/visibility.cc
  src/ceres_model.cc
)
target_include_directories(dag_runtime
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_features(dag_runtime PUBLIC cxx_std_17)
target_compile_options(dag_runtime PRIVATE -Wall -Wextra)
target_link_libraries(dag_runtime
  PUBLIC Eigen3::Eigen Ceres::ceres ${OpenCV_LIBS}
  PRIVATE nlohmann_json::nlohmann_json)
target_include_directories(dag_runtime SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

# dag_add_registered_models(<target> MODELS ...): generated models a program can pick
# by name.
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/DagRegisteredModels.cmake)

# A project outside dagc's tree that uses the installed package, as any user would
# (tests/package/CMakeLists.txt builds and runs it against `cmake --install`).
cmake_minimum_required(VERSION 3.18...3.25)
project(dagc_outside LANGUAGES CXX)

# The core alone: no Eigen, Ceres or OpenCV is looked for.
find_package(dagc 0.1 REQUIRED COMPONENTS core)
foreach(unwanted Eigen3::Eigen Ceres::ceres opencv_core)
  if(TARGET ${unwanted})
    message(FATAL_ERROR "find_package(dagc COMPONENTS core) brought in ${unwanted}")
  endif()
endforeach()

# Which files are models is dagc's to say: bar_part.dag is a part of bar.dag.
file(GLOB candidates ${CMAKE_CURRENT_SOURCE_DIR}/*.dag)
dagc_model_files(models ${candidates})
if(NOT models STREQUAL "${CMAKE_CURRENT_SOURCE_DIR}/bar.dag")
  message(FATAL_ERROR "dagc_model_files: expected bar.dag alone, got '${models}'")
endif()
dag_add_registered_models(outside_models MODELS ${models} NAMESPACE outside)
add_executable(outside_eval eval.cc)
target_link_libraries(outside_eval PRIVATE outside_models dagc::core)

# Then the Ceres part, with what it needs.
find_package(dagc 0.1 REQUIRED COMPONENTS ceres)
dagc_add_model(bar_direct MODEL bar.dag NAMESPACE direct)
get_target_property(struct bar_direct DAGC_MODEL_STRUCT)
if(NOT struct STREQUAL "Bar")
  message(FATAL_ERROR "dagc_add_model: struct '${struct}', expected Bar")
endif()
add_executable(outside_fit fit.cc)
target_link_libraries(outside_fit PRIVATE bar_direct dagc::ceres)

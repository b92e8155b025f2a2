cmake_minimum_required(VERSION 3.18)
project(dag_models LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

enable_testing()
include(GNUInstallDirs)

# The C++ dependencies, found once for every directory.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(GTest REQUIRED)

# The project's warnings: every target of this project links dag_warnings
# (PRIVATE), so the flags are written here only.
add_library(dag_warnings INTERFACE)
target_compile_options(dag_warnings INTERFACE -Wall -Wextra)

# dagc_add_model(<target> MODEL file.dag [NAMESPACE ns])
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/DagcModel.cmake)

add_subdirectory(runtime)
add_subdirectory(apps)
add_subdirectory(tests)

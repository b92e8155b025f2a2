cmake_minimum_required(VERSION 3.18...3.25)
# The version is the dagc package's (pyproject.toml), so that compiler and runtime
# are one release.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml dagc_version_line
     REGEX "^version = \"[0-9]+\\.[0-9]+\\.[0-9]+\"$")
string(REGEX REPLACE "^version = \"(.*)\"$" "\\1" dagc_version "${dagc_version_line}")
project(dagc VERSION ${dagc_version} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
# ccache, with paths taken relative to the checkout (CCACHE_BASEDIR) and the working
# directory left out of the hash (CCACHE_NOHASHDIR; the -g builds hash it otherwise):
# another clone of the same sources, such as CI's fresh one, hits the same cache.
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      CCACHE_BASEDIR=${CMAKE_CURRENT_SOURCE_DIR} CCACHE_NOHASHDIR=1 ${CCACHE_PROGRAM})
endif()

# The project's warnings: every target of this project links dag_warnings
# (PRIVATE), so the flags are written here only.
add_library(dag_warnings INTERFACE)
target_compile_options(dag_warnings INTERFACE -Wall -Wextra)

# `pip install .` (scikit-build-core sets SKBUILD): the Python package's native part
# only (python/), on the runtime's core; nothing else of the project is built.
if(SKBUILD)
  find_package(nlohmann_json 3.2 REQUIRED)
  set(DAG_CORE_ONLY ON)
  add_subdirectory(runtime)
  add_subdirectory(python)
  return()
endif()

enable_testing()
include(GNUInstallDirs)

# The C++ dependencies, found once for every directory.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(GTest REQUIRED)

# DAG_SANITIZE: the second build tree of tools/test (build-asan) builds everything with
# AddressSanitizer and UndefinedBehaviorSanitizer; any finding ends the program with an
# error, so the test that ran it fails.
option(DAG_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(DAG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Under AddressSanitizer Eigen stops trusting malloc's 16-byte alignment and frees
  # with its own header, while Ceres (built without it) allocates with plain malloc:
  # keep Ceres' choice, so the Eigen objects passed between them are freed as they
  # were allocated. Eigen's own assertions (on in this Debug tree) check the alignment.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  # The generated models unoptimised: a third of the compile time of -O1 for the
  # large ones, the same checks.
  set(DAGC_MODEL_COMPILE_OPTIONS -O0)
endif()

# The compiler: tools/setup passes -DDAGC; else the checkout's own, else dagc on PATH.
if(NOT DAGC AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/dagc)
  set(DAGC ${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/dagc)
endif()
# dagc_add_model(<target> MODEL file.dag [NAMESPACE ns]), dagc_model_files(...)
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/DagcModel.cmake)
if(NOT DAGC)
  message(FATAL_ERROR "dagc not found: run tools/setup, or pass -DDAGC=/path/to/dagc")
endif()

# The project's models: every file under models/ with a `model` line (imported parts
# have none). The apps register them by name; the tests compile and check them.
file(GLOB_RECURSE dag_model_candidates CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/models/*.dag)
list(SORT dag_model_candidates)
dagc_model_files(DAG_PROJECT_MODELS ${dag_model_candidates})

add_subdirectory(runtime)
add_subdirectory(apps)
add_subdirectory(tests)

# `cmake --install build --prefix DIR`: the runtime's libraries and headers, the
# programs (the glove's calibration poses with them: runtime/src/glove), and a package
# that another project finds with find_package(dagc) (cmake/dagcConfig.cmake.in).
set(DAGC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/dagc)
install(DIRECTORY runtime/include/dag DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(part core geometry ceres vision runtime)
  install(TARGETS dag_${part} EXPORT dagc_${part}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT dagc_${part} NAMESPACE dagc:: FILE dagc-${part}-targets.cmake
          DESTINATION ${DAGC_INSTALL_CMAKEDIR})
endforeach()
install(TARGETS dag-eval dag-render glove-sim glove-calibrate glove-view
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
include(CMakePackageConfigHelpers)
get_filename_component(DAGC_HINT_DIR ${DAGC} DIRECTORY)
configure_package_config_file(cmake/dagcConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/dagcConfig.cmake
  INSTALL_DESTINATION ${DAGC_INSTALL_CMAKEDIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dagcConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/dagcConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/dagcConfigVersion.cmake
  cmake/DagcModel.cmake
  runtime/cmake/DagRegisteredModels.cmake
  DESTINATION ${DAGC_INSTALL_CMAKEDIR})
install(FILES dagc/native/model_shim.cc dagc/native/model_abi.h
        DESTINATION ${DAGC_INSTALL_CMAKEDIR}/native)

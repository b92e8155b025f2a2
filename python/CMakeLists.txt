# dagc._native, the Python package's native part (python/native.cc), built by
# scikit-build-core for `pip install .` (the top-level CMakeLists.txt comes here when
# SKBUILD is set). It links the runtime's core only (dag_core: C++17 and
# nlohmann_json), for the interpreted DAG and the dag::Model interface.
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_native NB_STATIC native.cc)
target_include_directories(_native PRIVATE ${PROJECT_SOURCE_DIR}/dagc/native)
target_link_libraries(_native PRIVATE dag_core dag_warnings ${CMAKE_DL_LIBS})
install(TARGETS _native LIBRARY DESTINATION dagc)

# googletest suites of the C++ runtime (registered with ctest).
find_package(GTest REQUIRED)
include(GoogleTest)

set(DAG_RUNTIME_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

add_executable(dag_runtime_tests
  model_test.cc
  interpreter_test.cc
  eval_json_test.cc
)
target_link_libraries(dag_runtime_tests PRIVATE dag_runtime GTest::gtest GTest::gtest_main)
target_compile_options(dag_runtime_tests PRIVATE -Wall -Wextra)
target_compile_definitions(dag_runtime_tests PRIVATE
  DAG_TEST_DATA_DIR="${DAG_RUNTIME_TEST_DATA}")
gtest_discover_tests(dag_runtime_tests TEST_PREFIX "runtime." DISCOVERY_TIMEOUT 60)

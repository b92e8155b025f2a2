# googletest suites of the glove library (dag_glove): the protocol, the simulated
# unit byte for byte, and the driver over libserial against the unit on a pty.
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(dag_glove_tests
  protocol_test.cc
  simulated_unit_test.cc
  driver_test.cc
)
target_link_libraries(dag_glove_tests PRIVATE dag_glove GTest::gtest GTest::gtest_main)
target_compile_options(dag_glove_tests PRIVATE -Wall -Wextra)
gtest_discover_tests(dag_glove_tests TEST_PREFIX "glove." DISCOVERY_TIMEOUT 60)

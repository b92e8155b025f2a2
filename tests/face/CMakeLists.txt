# The face apps: the tracker on short synthetic sequences of face-synth (landmark
# error, lost and re-acquired), the JSON-lines schema, and the programs' handling
# of bad input.
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(dag_face_tests face_test.cc)
target_link_libraries(dag_face_tests PRIVATE dag_face dag_project_models GTest::gtest GTest::gtest_main
                      dag_warnings)
target_compile_definitions(dag_face_tests PRIVATE
  DAG_FACE_TRACKER="$<TARGET_FILE:face-tracker>"
  DAG_FACE_SYNTH="$<TARGET_FILE:face-synth>"
  DAG_OPENCV_DATA="/usr/share/doc/opencv-doc/examples/data")
add_dependencies(dag_face_tests face-tracker face-synth)
gtest_discover_tests(dag_face_tests TEST_PREFIX "face." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${DAG_TEST_ENVIRONMENT}")

# The face apps: the tracker on short synthetic sequences of face-synth (landmark
# error, lost and re-acquired), the JSON-lines schema, and the programs' handling
# of bad input.
find_package(GTest REQUIRED)
find_package(Python3 COMPONENTS Interpreter REQUIRED)
include(GoogleTest)

add_executable(dag_face_tests face_test.cc)
target_link_libraries(dag_face_tests PRIVATE dag_face dag_project_models GTest::gtest GTest::gtest_main
                      dag_warnings)
dag_test_paths(dag_face_tests
  DAG_FACE_TRACKER $<TARGET_FILE:face-tracker>
  DAG_FACE_SYNTH $<TARGET_FILE:face-synth>
  DAG_OPENCV_DATA /usr/share/doc/opencv-doc/examples/data)
add_dependencies(dag_face_tests face-tracker face-synth)
gtest_discover_tests(dag_face_tests TEST_PREFIX "face." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${DAG_TEST_ENVIRONMENT}")

# face-tracker's window on a virtual display (Xvfb), typed at with xdotool: the frames
# with the overlay, space holds one, Esc stops with the track and plot written.
add_test(NAME face.tracker.window
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/window_e2e.py
    --bin $<TARGET_FILE_DIR:face-tracker>
    --work ${CMAKE_CURRENT_BINARY_DIR}/tracker_window)
set_tests_properties(face.tracker.window PROPERTIES TIMEOUT 300)

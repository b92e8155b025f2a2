# googletest suites of the glove library (dag_glove): the protocol, the simulated
# unit byte for byte, and the driver over libserial against the unit on a pty.
include(GoogleTest)

add_executable(dag_glove_tests
  protocol_test.cc
  simulated_unit_test.cc
  driver_test.cc
  facts_unit_test.cc
  command_line_test.cc
  trackbars_test.cc
)
target_link_libraries(dag_glove_tests PRIVATE dag_glove GTest::gtest GTest::gtest_main dag_warnings)
gtest_discover_tests(dag_glove_tests TEST_PREFIX "glove." DISCOVERY_TIMEOUT 60)

# The calibration, the wearer, the conversion formula and glove-view's picture on
# the compiled hand model (models/hand), without a serial line.
add_executable(dag_glove_model_tests calibrate_test.cc view_test.cc)
target_link_libraries(dag_glove_model_tests PRIVATE
  dag_glove dag_project_models GTest::gtest GTest::gtest_main dag_warnings)
dag_test_paths(dag_glove_model_tests
  DAG_GLOVE_POSES ${PROJECT_SOURCE_DIR}/models/hand/calibration_poses.json
  DAG_GLOVE_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
gtest_discover_tests(dag_glove_model_tests TEST_PREFIX "glove." DISCOVERY_TIMEOUT 60)

# End to end over a pseudo-terminal: glove-sim with a true calibration that is not
# the model's default, glove-calibrate against it driven by a scripted wearer
# (tools/glove-wearer --check), the recovered calibration checked against the truth; clean,
# for the 18-sensor glove, with each of glove-sim's faults, and with all of them at once
# (22 and 18 sensors). The unit's clock runs 20x real time (glove-sim --speed): the same
# protocol, records, faults and wearer, in a twentieth of the wall time.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(glove_e2e_runs
  "clean|22|"
  "sensors18|18|"
  "drop_bytes|22|--drop-bytes 0.002"
  "garbage|22|--garbage 0.02"
  "unplug|22|--unplug 4:1"
  "disconnect|22|--disconnect 9:1.5"
  "all_faults|22|--drop-bytes 0.002 --garbage 0.02 --unplug 4:1 --disconnect 9:1.5"
  "sensors18_faults|18|--drop-bytes 0.002 --garbage 0.02 --unplug 4:1 --disconnect 9:1.5")
foreach(run IN LISTS glove_e2e_runs)
  string(REPLACE "|" ";" parts "${run}")
  list(GET parts 0 name)
  list(GET parts 1 sensors)
  list(LENGTH parts n)
  set(faults)
  if(n GREATER 2)
    list(GET parts 2 fault_text)
    separate_arguments(faults UNIX_COMMAND "${fault_text}")
  endif()
  add_test(NAME glove.e2e.${name}
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/glove-wearer --check
      --bin $<TARGET_FILE_DIR:glove-sim>
      --truth ${CMAKE_CURRENT_SOURCE_DIR}/data/truth_${sensors}.json
      --sensors ${sensors} --speed 20 --work ${CMAKE_CURRENT_BINARY_DIR}/e2e_${name}
      ${faults})
  set_tests_properties(glove.e2e.${name} PROPERTIES TIMEOUT 600)
endforeach()

# glove-view against glove-sim: --snapshot, the time per sample, usage errors.
add_test(NAME glove.view.snapshot
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/view_e2e.py
    --bin $<TARGET_FILE_DIR:glove-view>
    --calibration ${CMAKE_CURRENT_SOURCE_DIR}/data/truth_22.json
    --work ${CMAKE_CURRENT_BINARY_DIR}/view_snapshot)
set_tests_properties(glove.view.snapshot PROPERTIES TIMEOUT 300)

# glove-view's window on a virtual display (Xvfb), clicked and typed at with xdotool:
# the hand drawn, a trackbar moved, the calibration saved with `s`, closed with `q`.
add_test(NAME glove.view.window
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/window_e2e.py
    --bin $<TARGET_FILE_DIR:glove-view>
    --calibration ${CMAKE_CURRENT_SOURCE_DIR}/data/truth_22.json
    --work ${CMAKE_CURRENT_BINARY_DIR}/view_window)
set_tests_properties(glove.view.window PROPERTIES TIMEOUT 300)

# glove-sim and glove-calibrate on bad command lines and files, and an input that ends
# early: one-line errors, exit 2 for usage, nothing written.
add_test(NAME glove.usage
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/usage_e2e.py
    --bin $<TARGET_FILE_DIR:glove-sim>
    --truth ${CMAKE_CURRENT_SOURCE_DIR}/data/truth_22.json
    --work ${CMAKE_CURRENT_BINARY_DIR}/usage)
set_tests_properties(glove.usage PROPERTIES TIMEOUT 300)

# The programs installed into a scratch prefix, the prefix moved: they find the
# calibration poses installed beside them; a program copied without them says so.
add_test(NAME glove.installed
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/install_e2e.py
    --build ${PROJECT_BINARY_DIR} --cmake ${CMAKE_COMMAND}
    --truth ${CMAKE_CURRENT_SOURCE_DIR}/data/truth_22.json
    --work ${CMAKE_CURRENT_BINARY_DIR}/installed)
set_tests_properties(glove.installed PROPERTIES TIMEOUT 300)

# A second client written from cyberglove.md alone (ASCII and binary set-up,
# fixed-length reads, the light bit) against glove-sim in every mode, every record
# checked against what glove-sim says it sent (--sent).
add_test(NAME glove.facts_client
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/facts_client.py
    --bin $<TARGET_FILE_DIR:glove-sim>
    --truth ${CMAKE_CURRENT_SOURCE_DIR}/data/truth_22.json
    --truth18 ${CMAKE_CURRENT_SOURCE_DIR}/data/truth_18.json
    --work ${CMAKE_CURRENT_BINARY_DIR}/facts_client)
set_tests_properties(glove.facts_client PROPERTIES TIMEOUT 300)

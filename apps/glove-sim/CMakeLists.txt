add_executable(glove-sim main.cc)
target_link_libraries(glove-sim PRIVATE dag_glove dag_project_models dag_warnings)
target_compile_definitions(glove-sim PRIVATE
  DAG_GLOVE_POSES="${PROJECT_SOURCE_DIR}/models/hand/calibration_poses.json")

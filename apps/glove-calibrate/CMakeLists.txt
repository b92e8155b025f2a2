add_executable(glove-calibrate main.cc)
target_link_libraries(glove-calibrate PRIVATE dag_glove dag_project_models dag_warnings)

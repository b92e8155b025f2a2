add_executable(glove-sim main.cc)
target_link_libraries(glove-sim PRIVATE dag_glove dag_project_models dag_warnings)

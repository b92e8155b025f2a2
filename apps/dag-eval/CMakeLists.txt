add_executable(dag-eval main.cc)
target_link_libraries(dag-eval PRIVATE dag_project_models dag_core dag_warnings)

add_executable(dag-eval main.cc)
target_link_libraries(dag-eval PRIVATE dag_project_models dag_runtime)
target_compile_options(dag-eval PRIVATE -Wall -Wextra)

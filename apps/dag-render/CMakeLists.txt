add_executable(dag-render main.cc)
target_link_libraries(dag-render PRIVATE dag_project_models dag_runtime)
target_compile_options(dag-render PRIVATE -Wall -Wextra)

add_executable(dag-render main.cc)
target_link_libraries(dag-render PRIVATE dag_project_models dag_vision
                      opencv_imgcodecs dag_warnings)

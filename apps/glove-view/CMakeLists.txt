find_package(OpenCV REQUIRED COMPONENTS highgui imgcodecs)
add_executable(glove-view main.cc)
target_link_libraries(glove-view PRIVATE dag_glove dag_project_models
                      opencv_highgui opencv_imgcodecs dag_warnings)

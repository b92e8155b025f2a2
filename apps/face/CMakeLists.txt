# The face apps: face-synth (video with a known truth) and face-tracker (the
# paper's computer-vision application), one small main each over dag_face.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio video objdetect highgui)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(Ceres 2.1 REQUIRED)

add_library(dag_face STATIC cli.cc scene.cc synth.cc tracker.cc plot.cc)
target_include_directories(dag_face PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(dag_face SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(dag_face PUBLIC dag_ceres dag_vision ${OpenCV_LIBS}
                      PRIVATE nlohmann_json::nlohmann_json dag_warnings)
# Debian's opencv-data: the cascades of the face detector.
target_compile_definitions(dag_face PRIVATE
  DAG_FACE_CASCADE_DIR="/usr/share/opencv4/haarcascades")

add_executable(face-synth face_synth_main.cc)
target_link_libraries(face-synth PRIVATE dag_face dag_project_models dag_warnings)

add_executable(face-tracker face_tracker_main.cc)
target_link_libraries(face-tracker PRIVATE dag_face dag_project_models dag_warnings)

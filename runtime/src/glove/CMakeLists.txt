# dag_glove: the CyberGlove over libserial and what the glove programs share
# (protocol, simulated unit, pseudo-terminal, the session that survives faults,
# calibration, the simulated wearer). Headers: include/dag/glove/.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBSERIAL REQUIRED IMPORTED_TARGET libserial)

add_library(dag_glove STATIC
  protocol.cc
  simulated_unit.cc
  pty.cc
  cyberglove.cc
  unit_server.cc
  stream.cc
  calibration.cc
  poses.cc
  wearer.cc
  simulator.cc
  calibrate.cc
  view.cc
)
target_include_directories(dag_glove
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../../include>)
target_compile_features(dag_glove PUBLIC cxx_std_17)
target_link_libraries(dag_glove PUBLIC dag_ceres dag_vision dag_core
  PRIVATE PkgConfig::LIBSERIAL nlohmann_json::nlohmann_json opencv_imgproc dag_warnings)

# dag_glove: the CyberGlove over libserial and everything the glove programs
# share (protocol, simulated unit, pseudo-terminal). Headers: include/dag/glove/.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBSERIAL REQUIRED IMPORTED_TARGET libserial)

add_library(dag_glove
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
)
target_include_directories(dag_glove
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../../include>)
target_compile_features(dag_glove PUBLIC cxx_std_17)
target_compile_options(dag_glove PRIVATE -Wall -Wextra)
find_package(nlohmann_json 3.2 REQUIRED)
target_link_libraries(dag_glove PUBLIC dag_runtime
  PRIVATE PkgConfig::LIBSERIAL nlohmann_json::nlohmann_json)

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
  trackbars.cc
  command_line.cc
)
target_include_directories(dag_glove
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../../include>)
target_compile_features(dag_glove PUBLIC cxx_std_17)
target_link_libraries(dag_glove PUBLIC dag_ceres dag_vision dag_core
  PRIVATE PkgConfig::LIBSERIAL nlohmann_json::nlohmann_json opencv_imgproc dag_warnings)

# The calibration protocol goes with the programs, at the same place beside their bin
# directory in the build tree as installed (share/dagc/hand/): BundledPosesPath finds it
# from the running program, so an installed or moved tree needs no source tree.
set(DAG_GLOVE_POSES_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/dagc/hand)
file(RELATIVE_PATH dag_glove_poses_from_bin ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${DAG_GLOVE_POSES_INSTALL_DIR}/calibration_poses.json)
target_compile_definitions(dag_glove PRIVATE
  DAG_GLOVE_POSES_FROM_BIN="${dag_glove_poses_from_bin}")
get_filename_component(dag_glove_build_poses
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/${dag_glove_poses_from_bin} ABSOLUTE)
configure_file(${PROJECT_SOURCE_DIR}/models/hand/calibration_poses.json
               ${dag_glove_build_poses} COPYONLY)
install(FILES ${PROJECT_SOURCE_DIR}/models/hand/calibration_poses.json
        DESTINATION ${DAG_GLOVE_POSES_INSTALL_DIR})

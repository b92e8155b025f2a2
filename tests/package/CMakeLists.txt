# The installed package from outside: `cmake --install` into a scratch prefix, then a
# project of its own (outside/) that does find_package(dagc), dagc_model_files,
# dagc_add_model, dag_add_registered_models, links dagc::core and dagc::ceres, and runs.
# Not in the sanitizer tree: its libraries need the sanitizers' run time, which the
# package does not pass on.
if(DAG_SANITIZE)
  return()
endif()
add_test(NAME package.find_package
  COMMAND ${CMAKE_COMMAND}
    -DBUILD=${PROJECT_BINARY_DIR}
    -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/outside
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/work
    -DDAGC=${DAGC}
    -DGENERATOR=${CMAKE_GENERATOR}
    -DLAUNCHER=${CCACHE_PROGRAM}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/check.cmake)

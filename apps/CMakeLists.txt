# dag_project_models: every model under models/ (DAG_PROJECT_MODELS, the top-level
# CMakeLists.txt), compiled and registered by name, for the apps that let the user
# pick a model at run time (dag-eval, dag-render, ...: `--model face`).
if(DAG_PROJECT_MODELS)
  dag_add_registered_models(dag_project_models MODELS ${DAG_PROJECT_MODELS})
else()
  add_library(dag_project_models INTERFACE)  # nothing to register: IR files still work
  target_link_libraries(dag_project_models INTERFACE dagc::core)
endif()
# Every app lives in its own directory with a CMakeLists.txt; new ones are picked up
# without editing this file (CONFIGURE_DEPENDS re-globs at build time).
file(GLOB dag_app_lists CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT dag_app_lists)
foreach(list_file IN LISTS dag_app_lists)
  get_filename_component(app_dir ${list_file} DIRECTORY)
  add_subdirectory(${app_dir})
endforeach()

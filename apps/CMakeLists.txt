# dag_project_models: every model under models/ (DAG_PROJECT_MODELS, the top-level
# CMakeLists.txt), compiled and registered by name, for the apps that let the user
# pick a model at run time (dag-eval, dag-render, ...: `--model face`).
if(DAG_PROJECT_MODELS)
  dag_add_registered_models(dag_project_models MODELS ${DAG_PROJECT_MODELS})
  # The generated code is compiled with the project's warnings like the rest of it.
  get_target_property(project_model_libs dag_project_models DAG_MODEL_LIBRARIES)
  foreach(lib IN LISTS project_model_libs dag_project_models)
    target_link_libraries(${lib} PRIVATE dag_warnings)
  endforeach()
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

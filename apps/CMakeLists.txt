# dag_project_models: every model under models/ (those with a `model` line; imported
# parts have none), compiled and registered by name, for the apps that let the user
# pick a model at run time (dag-eval, dag-render, ...: `--model face`).
if(NOT DAGC AND EXISTS ${PROJECT_SOURCE_DIR}/.venv/bin/dagc)
  set(DAGC ${PROJECT_SOURCE_DIR}/.venv/bin/dagc)
endif()
if(NOT COMMAND dagc_add_model AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DagcModel.cmake)
  include(${PROJECT_SOURCE_DIR}/cmake/DagcModel.cmake)
endif()
file(GLOB_RECURSE dag_project_model_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/models/*.dag)
set(dag_project_model_list)
foreach(model_file IN LISTS dag_project_model_files)
  file(STRINGS ${model_file} has_model REGEX "^[ \t]*model[ \t]+[A-Za-z_]")
  if(has_model)
    list(APPEND dag_project_model_list ${model_file})
  endif()
endforeach()
list(SORT dag_project_model_list)
if(dag_project_model_list AND COMMAND dagc_add_model AND DAGC)
  dag_add_registered_models(dag_project_models MODELS ${dag_project_model_list})
else()
  add_library(dag_project_models INTERFACE)  # nothing to register: IR files still work
  target_link_libraries(dag_project_models INTERFACE dag_core)
endif()

# Every app lives in its own directory with a CMakeLists.txt; new ones are picked up
# without editing this file (CONFIGURE_DEPENDS re-globs at build time).
file(GLOB dag_app_lists CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT dag_app_lists)
foreach(list_file IN LISTS dag_app_lists)
  get_filename_component(app_dir ${list_file} DIRECTORY)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${app_dir}/CMakeLists.txt)
    add_subdirectory(${app_dir})
  endif()
endforeach()

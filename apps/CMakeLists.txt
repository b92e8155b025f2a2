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

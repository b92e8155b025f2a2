# Every test suite lives in its own directory with a CMakeLists.txt; new suites
# (tests/generated, ...) are picked up without editing this file (CONFIGURE_DEPENDS
# re-globs at build time).
file(GLOB dag_test_lists CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT dag_test_lists)
foreach(list_file IN LISTS dag_test_lists)
  get_filename_component(test_dir ${list_file} DIRECTORY)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${test_dir}/CMakeLists.txt)
    add_subdirectory(${test_dir})
  endif()
endforeach()

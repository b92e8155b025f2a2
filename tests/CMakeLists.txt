# The acceptance set (cases, models, bad models) is read in place from
# ../shared/acceptance, never copied. Without it, what is built from it cannot be
# built: each such suite is replaced by a test that fails and says so
# (dag_add_missing_acceptance_test), so a missing set is never a green run.
get_filename_component(dag_acceptance_default ${PROJECT_SOURCE_DIR}/../shared/acceptance ABSOLUTE)
set(DAG_ACCEPTANCE_DIR ${dag_acceptance_default} CACHE PATH
    "the acceptance set (default: ../shared/acceptance beside the checkout)")
if(EXISTS ${DAG_ACCEPTANCE_DIR}/cases.json)
  set(DAG_HAVE_ACCEPTANCE TRUE)
  file(GLOB DAG_ACCEPTANCE_MODELS CONFIGURE_DEPENDS ${DAG_ACCEPTANCE_DIR}/models/*.dag)
  list(SORT DAG_ACCEPTANCE_MODELS)
else()
  set(DAG_HAVE_ACCEPTANCE FALSE)
  set(DAG_ACCEPTANCE_MODELS)
  message(WARNING "${DAG_ACCEPTANCE_DIR}/cases.json not found: the tests built from "
                  "the acceptance set fail")
endif()

# dag_add_missing_acceptance_test(<test name> <what it stands for>)
function(dag_add_missing_acceptance_test name what)
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND}
           "-DMESSAGE=${what}: ${DAG_ACCEPTANCE_DIR}/cases.json not found"
           -P ${PROJECT_SOURCE_DIR}/tests/fail.cmake)
endfunction()

# dag_test_paths(<target> NAME PATH [NAME PATH ...]): NAME, in the target's sources,
# is PATH as a std::string (tests/test_paths.h), written on the compile command relative
# to the programs' directory (build/bin) rather than as the absolute path of this
# checkout, so that ccache serves another clone of the same sources from its cache.
# A PATH may be a generator expression such as $<TARGET_FILE:prog>.
function(dag_test_paths target)
  set(args ${ARGN})
  list(LENGTH args n)
  math(EXPR odd "${n} % 2")
  if(n EQUAL 0 OR odd)
    message(FATAL_ERROR "dag_test_paths(${target} NAME PATH ...): pairs wanted")
  endif()
  set(definitions)
  while(args)
    list(POP_FRONT args name path)
    if(path MATCHES "^\\$<TARGET_FILE:(.*)>$")
      set(relative "$<TARGET_FILE_NAME:${CMAKE_MATCH_1}>")  # every program is in bin/
    else()
      file(RELATIVE_PATH relative ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${path})
    endif()
    list(APPEND definitions "${name}=::dag_test::FromProgramDir(\"${relative}\")")
  endwhile()
  target_compile_definitions(${target} PRIVATE ${definitions})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endfunction()

# googletest's TempDir() is /tmp unless TEST_TMPDIR says otherwise; tests that write
# files under fixed names there (tests/face, tests/runtime) would overwrite each other's
# when two build trees run at once (build/ and build-asan/, two checkouts). Each tree
# gets its own directory, passed to those suites with DAG_TEST_ENVIRONMENT.
set(DAG_TEST_TMPDIR ${CMAKE_BINARY_DIR}/test-tmp)
file(MAKE_DIRECTORY ${DAG_TEST_TMPDIR})
set(DAG_TEST_ENVIRONMENT "TEST_TMPDIR=${DAG_TEST_TMPDIR}")

# Every test suite lives in its own directory with a CMakeLists.txt; new suites
# (tests/generated, ...) are picked up without editing this file (CONFIGURE_DEPENDS
# re-globs at build time).
file(GLOB dag_test_lists CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT dag_test_lists)
foreach(list_file IN LISTS dag_test_lists)
  get_filename_component(test_dir ${list_file} DIRECTORY)
  add_subdirectory(${test_dir})
endforeach()

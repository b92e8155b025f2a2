# googletest of the generated C++: every acceptance model (read in place from
# ../shared/acceptance, never copied) and every model under models/ is compiled with
# dagc_add_model; make_reference.py runs `dagc eval` at build time for each acceptance
# case and for seeded random parameters; the tests check Evaluate, EvaluateSparse,
# EvaluatePrepared and EvaluateLod against it (1e-9) and the Jacobians against central
# finite differences (1e-6), and that cube_simple equals cube_ghost. Every acceptance
# model is compiled twice: as dagc writes it by default (namespace dag_models), and with
# its Jacobian written by non-temporal stores, as dagc does past 8 MiB (--stream-bytes 0,
# namespace dag_streamed, suites Streamed_<Model>); both are also checked with output
# buffers that start 8 bytes past a 16-byte boundary. The project's models (models/) are
# big and compiled once per build: the tests check the very libraries the apps link
# (dag_project_models, default namespace); the acceptance models cover the streamed
# stores.
get_filename_component(dag_bin_dir ${DAGC} DIRECTORY)
if(EXISTS ${dag_bin_dir}/python)
  set(dag_python ${dag_bin_dir}/python)
else()
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(dag_python ${Python3_EXECUTABLE})
endif()

set(dag_models ${DAG_ACCEPTANCE_MODELS} ${DAG_PROJECT_MODELS})
list(SORT dag_models)
if(NOT DAG_HAVE_ACCEPTANCE)
  dag_add_missing_acceptance_test(generated.acceptance
    "the generated code of the acceptance models and cases")
endif()

set(test_sources)
set(test_libs)
set(references)
set(project_model_libs)
if(TARGET dag_project_models)
  get_target_property(project_model_libs dag_project_models DAG_MODEL_LIBRARIES)
endif()
foreach(model_file IN LISTS dag_models)
  dagc_model_name(model ${model_file})
  set(lib)
  foreach(project_lib IN LISTS project_model_libs)
    get_target_property(project_model ${project_lib} DAGC_MODEL_NAME)
    if(project_model STREQUAL model AND model_file IN_LIST DAG_PROJECT_MODELS)
      set(lib ${project_lib})
    endif()
  endforeach()
  if(lib)
    set(variants ${lib})
    list(APPEND test_libs ${lib})
  else()
    set(lib dagc_test_model_${model})
    dagc_add_model(${lib} MODEL ${model_file})
    set(streamed dagc_test_streamed_${model})
    dagc_add_model(${streamed} MODEL ${model_file} NAMESPACE dag_streamed
                   OPTIONS --stream-bytes 0)
    set(variants ${lib} ${streamed})
    list(APPEND test_libs ${lib} ${streamed})
  endif()

  set(ref ${CMAKE_CURRENT_BINARY_DIR}/reference/${model}.ref)
  add_custom_command(
    OUTPUT ${ref}
    COMMAND ${dag_python} ${CMAKE_CURRENT_SOURCE_DIR}/make_reference.py
            --dagc ${DAGC} --model ${model_file} --cases ${DAG_ACCEPTANCE_DIR}/cases.json
            --output ${ref} --depfile ${ref}.d
    DEPENDS ${model_file} ${CMAKE_CURRENT_SOURCE_DIR}/make_reference.py
    DEPFILE ${ref}.d
    COMMENT "dagc eval: reference results of ${model}"
    VERBATIM)
  list(APPEND references ${ref})

  get_target_property(struct ${lib} DAGC_MODEL_STRUCT)  # as dagc names it
  set(DAG_MODEL ${model})
  # No absolute path of the checkout in the test's source (ccache serves other clones):
  # the model by its file's name, the reference relative to the programs' directory
  # (tests/test_paths.h), the header relative to the test's source.
  get_filename_component(DAG_MODEL_FILE ${model_file} NAME)
  set(DAG_STRUCT ${struct})
  file(RELATIVE_PATH DAG_REFERENCE ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${ref})
  # Both builds' directories are on the include path: name each header by its path.
  foreach(target IN LISTS variants)
    get_target_property(header ${target} DAGC_MODEL_HEADER)
    file(RELATIVE_PATH DAG_HEADER ${CMAKE_CURRENT_BINARY_DIR} ${header})
    get_target_property(DAG_NAMESPACE ${target} DAGC_MODEL_NAMESPACE)
    if(target STREQUAL "${lib}")
      set(DAG_SUITE Generated_${struct})
      set(DAG_VARIANT_NOTE "")
    else()
      set(DAG_SUITE Streamed_${struct})
      set(DAG_VARIANT_NOTE " with --stream-bytes 0")
    endif()
    set(test_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_test.cc)
    configure_file(model_test.cc.in ${test_file} @ONLY)
    list(APPEND test_sources ${test_file})
  endforeach()
endforeach()

add_custom_target(dagc_generated_references DEPENDS ${references})
list(FIND test_libs dagc_test_model_cube_simple has_simple)
list(FIND test_libs dagc_test_model_cube_ghost has_ghost)
if(has_simple GREATER -1 AND has_ghost GREATER -1)
  list(APPEND test_sources cube_equal_test.cc)
endif()
add_executable(dagc_generated_tests ${test_sources})
add_dependencies(dagc_generated_tests dagc_generated_references)
target_include_directories(dagc_generated_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(dagc_generated_tests PRIVATE
  ${test_libs} GTest::gtest GTest::gtest_main dag_warnings)
foreach(lib IN LISTS test_libs)  # the generated code is warning-free too
  target_link_libraries(${lib} PRIVATE dag_warnings)
endforeach()
include(GoogleTest)
gtest_discover_tests(dagc_generated_tests TEST_PREFIX "generated." DISCOVERY_TIMEOUT 60)

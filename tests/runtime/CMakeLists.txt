# googletest suites of the C++ runtime (registered with ctest).
include(GoogleTest)

set(DAG_RUNTIME_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

add_executable(dag_runtime_tests
  model_test.cc
  interpreter_test.cc
  eval_json_test.cc
  number_test.cc
  camera_test.cc
  mesh_test.cc
  render_test.cc
  visibility_test.cc
  ceres_test.cc
  evaluation_order_test.cc
  output_file_test.cc
)
target_link_libraries(dag_runtime_tests PRIVATE
  dag_runtime GTest::gtest GTest::gtest_main dag_warnings)
# evaluation_order_test.cc tests the interpreted DAG's evaluator (runtime/src/ir_dag.h)
target_include_directories(dag_runtime_tests PRIVATE ${PROJECT_SOURCE_DIR}/runtime/src)
dag_test_paths(dag_runtime_tests DAG_TEST_DATA_DIR ${DAG_RUNTIME_TEST_DATA})
gtest_discover_tests(dag_runtime_tests TEST_PREFIX "runtime." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${DAG_TEST_ENVIRONMENT}")

# Its own program: it replaces the global operator new to count allocations.
add_executable(dag_runtime_alloc_tests ceres_alloc_test.cc)
target_link_libraries(dag_runtime_alloc_tests PRIVATE
  dag_ceres GTest::gtest GTest::gtest_main dag_warnings)
dag_test_paths(dag_runtime_alloc_tests DAG_TEST_DATA_DIR ${DAG_RUNTIME_TEST_DATA})
gtest_discover_tests(dag_runtime_alloc_tests TEST_PREFIX "runtime." DISCOVERY_TIMEOUT 60)

# The IR of every acceptance model and every model of the project, written by
# `dagc ir` at test time (fixture tests runtime.acceptance.ir.*, so that a dagc that is
# still being written never breaks the build), named after the model.
set(DAG_ACCEPTANCE_IR_DIR ${CMAKE_CURRENT_BINARY_DIR}/acceptance_ir)
add_test(NAME runtime.acceptance.ir_dir
  COMMAND ${CMAKE_COMMAND} -E make_directory ${DAG_ACCEPTANCE_IR_DIR})
set_tests_properties(runtime.acceptance.ir_dir PROPERTIES
  FIXTURES_SETUP runtime_acceptance_ir_dir)
set(project_model_names)
foreach(model_file IN LISTS DAG_PROJECT_MODELS)
  dagc_model_name(name ${model_file})
  list(APPEND project_model_names ${name})
endforeach()
foreach(model_file IN LISTS DAG_ACCEPTANCE_MODELS DAG_PROJECT_MODELS)
  dagc_model_name(model ${model_file})
  add_test(NAME runtime.acceptance.ir.${model}
    COMMAND ${DAGC} ir ${model_file} -o ${DAG_ACCEPTANCE_IR_DIR}/${model}.json)
  set_tests_properties(runtime.acceptance.ir.${model} PROPERTIES
    FIXTURES_SETUP runtime_acceptance_ir FIXTURES_REQUIRED runtime_acceptance_ir_dir)
endforeach()

# The acceptance cases (../shared/acceptance, read in place) through the interpreter
# and dag-eval.
if(DAG_HAVE_ACCEPTANCE)
  add_executable(dag_acceptance_tests acceptance_test.cc)
  target_link_libraries(dag_acceptance_tests PRIVATE
    dag_core nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main dag_warnings)
  dag_test_paths(dag_acceptance_tests
    DAG_TEST_DATA_DIR ${DAG_RUNTIME_TEST_DATA}
    DAG_ACCEPTANCE_DIR ${DAG_ACCEPTANCE_DIR}
    DAG_ACCEPTANCE_IR_DIR ${DAG_ACCEPTANCE_IR_DIR}
    DAG_EVAL_BINARY $<TARGET_FILE:dag-eval>)
  add_dependencies(dag_acceptance_tests dag-eval)
  gtest_discover_tests(dag_acceptance_tests TEST_PREFIX "runtime.acceptance."
    DISCOVERY_TIMEOUT 60
    PROPERTIES FIXTURES_REQUIRED runtime_acceptance_ir)
else()
  dag_add_missing_acceptance_test(runtime.acceptance "the acceptance cases through the interpreter")
endif()

# The generated C++ of every acceptance model and of the project's models
# (dag_project_models), registered by name, against the interpreter and the
# acceptance cases (GeneratedAcceptanceTest reads cases.json at run time: it fails
# without it).
set(acceptance_only)
foreach(model_file IN LISTS DAG_ACCEPTANCE_MODELS)
  dagc_model_name(model ${model_file})
  if(NOT model IN_LIST project_model_names)  # else registered by dag_project_models
    list(APPEND acceptance_only ${model_file})
  endif()
endforeach()
set(generated_tests_models)
if(acceptance_only)
  dag_add_registered_models(dag_runtime_test_models MODELS ${acceptance_only})
  set(generated_tests_models dag_runtime_test_models)
endif()
add_executable(dag_generated_tests generated_test.cc)
target_link_libraries(dag_generated_tests PRIVATE ${generated_tests_models}
  dag_project_models dag_core nlohmann_json::nlohmann_json
  GTest::gtest GTest::gtest_main dag_warnings)
dag_test_paths(dag_generated_tests
  DAG_TEST_DATA_DIR ${DAG_RUNTIME_TEST_DATA}
  DAG_ACCEPTANCE_DIR ${DAG_ACCEPTANCE_DIR}
  DAG_ACCEPTANCE_IR_DIR ${DAG_ACCEPTANCE_IR_DIR})
gtest_discover_tests(dag_generated_tests TEST_PREFIX "runtime.generated."
  DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED runtime_acceptance_ir)

# The programs themselves.
add_executable(dag_apps_tests apps_test.cc)
target_link_libraries(dag_apps_tests PRIVATE
  dag_core opencv_imgcodecs GTest::gtest GTest::gtest_main dag_warnings)
dag_test_paths(dag_apps_tests
  DAG_TEST_DATA_DIR ${DAG_RUNTIME_TEST_DATA}
  DAG_EVAL_BINARY $<TARGET_FILE:dag-eval>
  DAG_RENDER_BINARY $<TARGET_FILE:dag-render>)
add_dependencies(dag_apps_tests dag-eval dag-render)
gtest_discover_tests(dag_apps_tests TEST_PREFIX "runtime.apps." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${DAG_TEST_ENVIRONMENT}")

# googletest suites of the C++ runtime (registered with ctest).
include(GoogleTest)

set(DAG_RUNTIME_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

add_executable(dag_runtime_tests
  model_test.cc
  interpreter_test.cc
  eval_json_test.cc
  camera_test.cc
  mesh_test.cc
  render_test.cc
  visibility_test.cc
  ceres_test.cc
)
target_link_libraries(dag_runtime_tests PRIVATE
  dag_runtime GTest::gtest GTest::gtest_main dag_warnings)
target_compile_definitions(dag_runtime_tests PRIVATE
  DAG_TEST_DATA_DIR="${DAG_RUNTIME_TEST_DATA}")
gtest_discover_tests(dag_runtime_tests TEST_PREFIX "runtime." DISCOVERY_TIMEOUT 60)

# Its own program: it replaces the global operator new to count allocations.
add_executable(dag_runtime_alloc_tests ceres_alloc_test.cc)
target_link_libraries(dag_runtime_alloc_tests PRIVATE
  dag_ceres GTest::gtest GTest::gtest_main dag_warnings)
target_compile_definitions(dag_runtime_alloc_tests PRIVATE
  DAG_TEST_DATA_DIR="${DAG_RUNTIME_TEST_DATA}")
gtest_discover_tests(dag_runtime_alloc_tests TEST_PREFIX "runtime." DISCOVERY_TIMEOUT 60)

# The acceptance cases through the interpreter. The IR is written by `dagc ir` at
# test time (fixture tests), so a dagc that is still being written never breaks
# the build; the acceptance files are read in place from ../shared/acceptance.
get_filename_component(DAG_ACCEPTANCE_DIR ${PROJECT_SOURCE_DIR}/../shared/acceptance ABSOLUTE)
if(DAGC)
  set(DAG_DAGC ${DAGC})
else()
  set(DAG_DAGC ${PROJECT_SOURCE_DIR}/.venv/bin/dagc)
endif()
if(EXISTS ${DAG_ACCEPTANCE_DIR}/cases.json)
  set(DAG_ACCEPTANCE_IR_DIR ${CMAKE_CURRENT_BINARY_DIR}/acceptance_ir)
  file(GLOB acceptance_models CONFIGURE_DEPENDS ${DAG_ACCEPTANCE_DIR}/models/*.dag)
  # The project's own models (apps/ registers them as dag_project_models) get
  # their IR written too, so the generated tests compare them with the interpreter.
  file(GLOB_RECURSE project_model_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/models/*.dag)
  set(project_models)
  set(project_model_names)
  foreach(model_file IN LISTS project_model_files)
    file(STRINGS ${model_file} model_line REGEX "^[ \t]*model[ \t]+[A-Za-z_][A-Za-z0-9_]*")
    if(model_line)  # imported parts have no `model` line
      list(GET model_line 0 model_line)
      string(REGEX REPLACE "^[ \t]*model[ \t]+([A-Za-z_][A-Za-z0-9_]*).*$" "\\1" name "${model_line}")
      list(APPEND project_models ${model_file})
      list(APPEND project_model_names ${name})
    endif()
  endforeach()
  foreach(model_file IN LISTS acceptance_models project_models)
    get_filename_component(model ${model_file} NAME_WE)
    add_test(NAME runtime.acceptance.ir.${model}
      COMMAND ${DAG_DAGC} ir ${model_file} -o ${DAG_ACCEPTANCE_IR_DIR}/${model}.json)
    set_tests_properties(runtime.acceptance.ir.${model} PROPERTIES
      FIXTURES_SETUP runtime_acceptance_ir FIXTURES_REQUIRED runtime_acceptance_ir_dir)
  endforeach()
  add_test(NAME runtime.acceptance.ir_dir
    COMMAND ${CMAKE_COMMAND} -E make_directory ${DAG_ACCEPTANCE_IR_DIR})
  set_tests_properties(runtime.acceptance.ir_dir PROPERTIES
    FIXTURES_SETUP runtime_acceptance_ir_dir)

  add_executable(dag_acceptance_tests acceptance_test.cc)
  target_link_libraries(dag_acceptance_tests PRIVATE
    dag_core nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main dag_warnings)
  target_compile_definitions(dag_acceptance_tests PRIVATE
    DAG_TEST_DATA_DIR="${DAG_RUNTIME_TEST_DATA}"
    DAG_ACCEPTANCE_DIR="${DAG_ACCEPTANCE_DIR}"
    DAG_ACCEPTANCE_IR_DIR="${DAG_ACCEPTANCE_IR_DIR}"
    DAG_EVAL_BINARY="$<TARGET_FILE:dag-eval>")
  add_dependencies(dag_acceptance_tests dag-eval)
  gtest_discover_tests(dag_acceptance_tests TEST_PREFIX "runtime.acceptance."
    DISCOVERY_TIMEOUT 60
    PROPERTIES FIXTURES_REQUIRED runtime_acceptance_ir)

  # The generated C++ of the acceptance models (dagc_add_model), registered by name,
  # against the interpreter.
  if(NOT COMMAND dagc_add_model AND EXISTS ${PROJECT_SOURCE_DIR}/cmake/DagcModel.cmake)
    include(${PROJECT_SOURCE_DIR}/cmake/DagcModel.cmake)
  endif()
  if(COMMAND dagc_add_model AND EXISTS ${DAG_DAGC})
    set(DAGC ${DAG_DAGC})
    set(generated_dir ${CMAKE_CURRENT_BINARY_DIR}/acceptance_generated)
    set(generated_libs)
    set(registrations "// Written by tests/runtime/CMakeLists.txt: the acceptance models, by name.\n")
    foreach(model_file IN LISTS acceptance_models)
      get_filename_component(model ${model_file} NAME_WE)
      if(model IN_LIST project_model_names)
        continue()  # registered by dag_project_models already
      endif()
      dagc_add_model(dag_runtime_test_model_${model} MODEL ${model_file})
      list(APPEND generated_libs dag_runtime_test_model_${model})
      # snake_case model name -> the generated CamelCase struct
      string(REPLACE "_" ";" parts ${model})
      set(class "")
      foreach(part IN LISTS parts)
        string(SUBSTRING ${part} 0 1 first)
        string(SUBSTRING ${part} 1 -1 rest)
        string(TOUPPER ${first} first)
        string(APPEND class ${first}${rest})
      endforeach()
      string(APPEND registrations "#include \"${model}.h\"\n")
      string(APPEND registrations "DAG_REGISTER_MODEL(${model}, dag_models::${class});\n")
    endforeach()
    file(CONFIGURE OUTPUT ${generated_dir}/acceptance_models.cc
         CONTENT "#include \"dag/registry.h\"\n${registrations}")
    add_executable(dag_generated_tests generated_test.cc ${generated_dir}/acceptance_models.cc)
    # The project's models too (apps/CMakeLists.txt), when there are any.
    target_link_libraries(dag_generated_tests PRIVATE ${generated_libs}
      $<TARGET_NAME_IF_EXISTS:dag_project_models>
      dag_core nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main dag_warnings)
    target_compile_definitions(dag_generated_tests PRIVATE
      DAG_TEST_DATA_DIR="${DAG_RUNTIME_TEST_DATA}"
      DAG_ACCEPTANCE_DIR="${DAG_ACCEPTANCE_DIR}"
      DAG_ACCEPTANCE_IR_DIR="${DAG_ACCEPTANCE_IR_DIR}")
    gtest_discover_tests(dag_generated_tests TEST_PREFIX "runtime.generated."
      DISCOVERY_TIMEOUT 60
      PROPERTIES FIXTURES_REQUIRED runtime_acceptance_ir)
  endif()
else()
  message(STATUS "runtime tests: ${DAG_ACCEPTANCE_DIR} not found, acceptance tests skipped")
endif()

# The programs themselves.
add_executable(dag_apps_tests apps_test.cc)
target_link_libraries(dag_apps_tests PRIVATE
  dag_core opencv_imgcodecs GTest::gtest GTest::gtest_main dag_warnings)
target_compile_definitions(dag_apps_tests PRIVATE
  DAG_TEST_DATA_DIR="${DAG_RUNTIME_TEST_DATA}"
  DAG_EVAL_BINARY="$<TARGET_FILE:dag-eval>"
  DAG_RENDER_BINARY="$<TARGET_FILE:dag-render>")
add_dependencies(dag_apps_tests dag-eval dag-render)
gtest_discover_tests(dag_apps_tests TEST_PREFIX "runtime.apps." DISCOVERY_TIMEOUT 60)

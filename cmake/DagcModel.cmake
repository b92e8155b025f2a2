# dagc_add_model(<target> MODEL <file.dag> [NAMESPACE <ns>] [OUTPUT_DIR <dir>]
#                [OPTIONS <dagc compile option>...] [PYTHON])
#
# Compiles a .dag model with `dagc compile` into <dir>/<model>.h and <dir>/<model>.cc
# (<model> is the name on the file's `model` line; <dir> defaults to
# ${CMAKE_CURRENT_BINARY_DIR}/dagc/<target>) and builds them into the static library
# <target>. Linking <target> gives `#include "<model>.h"` and the struct
# <ns>::<CamelCaseModel> (default namespace dag_models); see spec/generated-api.md.
# OPTIONS are passed on to `dagc compile` (e.g. `--stream-bytes 0`, spec/cli.md).
# The target's properties DAGC_MODEL_NAME, DAGC_MODEL_STRUCT, DAGC_MODEL_HEADER and
# DAGC_MODEL_NAMESPACE say what was generated. The variable DAGC_MODEL_COMPILE_OPTIONS,
# when set, adds compile options to every generated library (e.g. -march=native).
# PYTHON also builds <target>_python, the shared library <dir>/lib<model>.so that
# Python's dagc.load opens as it is (the C ABI shim of dagc/native, spec/python.md).
#
# dagc_model_files(<var> <file.dag>...)
#
# Sets <var> to the files among the given ones that are models (a `model` line, as
# dagc reads them), in their order, leaving out the parts that models import.
#
# dagc_model_name(<var> <file.dag>)
#
# Sets <var> to the model's name (its `model` line), or to "" for a part.
#
# What the files are called, and the struct, is dagc's to say: both functions ask
# `dagc names` at configure time (once per file). The code is regenerated exactly when
# one of its inputs changes: dagc writes a depfile listing the model, its imports,
# meshes and weight files, and dagc's own sources and templates. Editing a model file
# re-runs CMake (its name may have changed).
#
# The compiler is ${DAGC}: set it (-DDAGC=/path/to/.venv/bin/dagc) or have `dagc` on
# PATH. From another project: find_package(dagc) (which includes this file), or
#   include(/path/to/dagc/cmake/DagcModel.cmake)
#   dagc_add_model(face_model MODEL models/face.dag NAMESPACE my_app)
#   target_link_libraries(my_tracker PRIVATE face_model)

if(NOT DAGC)
  find_program(DAGC dagc)
endif()
# The C ABI shim of dagc_add_model(... PYTHON): beside this file when installed, in
# the Python package's sources in the repository.
foreach(dir "${CMAKE_CURRENT_LIST_DIR}/native" "${CMAKE_CURRENT_LIST_DIR}/../dagc/native")
  if(NOT DAGC_SHIM_DIR AND EXISTS "${dir}/model_shim.cc")
    get_filename_component(DAGC_SHIM_DIR "${dir}" ABSOLUTE)
  endif()
endforeach()
if(POLICY CMP0116)
  cmake_policy(SET CMP0116 NEW)  # depfile paths are absolute either way
endif()

# _dagc_names(<file.dag>...): runs `dagc names` once for the files not asked about
# before in this configure run. The answers are the global properties
# DAGC_NAMES:<absolute path> = <name>;<struct>;<header>;<source>, all "-" for a part.
function(_dagc_names)
  if(NOT DAGC)
    message(FATAL_ERROR "dagc not found: set -DDAGC=/path/to/.venv/bin/dagc or put dagc "
                        "on PATH")
  endif()
  set(todo)
  foreach(file IN LISTS ARGN)
    get_filename_component(file "${file}" ABSOLUTE)
    get_property(known GLOBAL PROPERTY "DAGC_NAMES:${file}" SET)
    if(NOT known)
      list(APPEND todo "${file}")
    endif()
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${file}")
  endforeach()
  if(NOT todo)
    return()
  endif()
  execute_process(COMMAND "${DAGC}" names ${todo}
                  OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${DAGC} names: ${err}")
  endif()
  string(REPLACE "\n" ";" lines "${out}")
  set(answered 0)
  foreach(line IN LISTS lines)
    if(line STREQUAL "")
      continue()
    endif()
    string(REPLACE "\t" ";" fields "${line}")
    list(LENGTH fields n)
    if(NOT n EQUAL 5)
      message(FATAL_ERROR "${DAGC} names: unexpected line '${line}'")
    endif()
    list(GET fields 4 file)
    list(SUBLIST fields 0 4 facts)
    set_property(GLOBAL PROPERTY "DAGC_NAMES:${file}" "${facts}")
    math(EXPR answered "${answered} + 1")
  endforeach()
  list(LENGTH todo asked)
  if(NOT answered EQUAL asked)
    message(FATAL_ERROR "${DAGC} names: ${answered} answers for ${asked} files")
  endif()
endfunction()

function(dagc_model_name var file)
  _dagc_names("${file}")
  get_filename_component(file "${file}" ABSOLUTE)
  get_property(facts GLOBAL PROPERTY "DAGC_NAMES:${file}")
  list(GET facts 0 name)
  if(name STREQUAL "-")
    set(name "")
  endif()
  set(${var} "${name}" PARENT_SCOPE)
endfunction()

function(dagc_model_files var)
  _dagc_names(${ARGN})
  set(models)
  foreach(file IN LISTS ARGN)
    get_filename_component(abs "${file}" ABSOLUTE)
    get_property(facts GLOBAL PROPERTY "DAGC_NAMES:${abs}")
    list(GET facts 0 name)
    if(NOT name STREQUAL "-")
      list(APPEND models "${file}")
    endif()
  endforeach()
  set(${var} "${models}" PARENT_SCOPE)
endfunction()

function(dagc_add_model target)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "PYTHON" "MODEL;NAMESPACE;OUTPUT_DIR" "OPTIONS")
  if(ARG_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "dagc_add_model: unknown arguments: ${ARG_UNPARSED_ARGUMENTS}")
  endif()
  if(NOT ARG_MODEL)
    message(FATAL_ERROR "dagc_add_model(${target}): MODEL <file.dag> is required")
  endif()
  get_filename_component(model_file "${ARG_MODEL}" ABSOLUTE)
  if(NOT EXISTS "${model_file}")
    message(FATAL_ERROR "dagc_add_model(${target}): no such model file: ${model_file}")
  endif()
  if(NOT ARG_NAMESPACE)
    set(ARG_NAMESPACE dag_models)
  endif()
  if(NOT ARG_OUTPUT_DIR)
    set(ARG_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/dagc/${target}")
  endif()

  # The generated files are named after the model's `model` line: dagc says how.
  _dagc_names("${model_file}")
  get_property(facts GLOBAL PROPERTY "DAGC_NAMES:${model_file}")
  list(GET facts 0 model)
  if(model STREQUAL "-")
    message(FATAL_ERROR "dagc_add_model(${target}): ${model_file} has no `model <name>;` "
                        "line (a part that models import)")
  endif()
  list(GET facts 1 struct)
  list(GET facts 2 header_name)
  list(GET facts 3 source_name)
  set(header "${ARG_OUTPUT_DIR}/${header_name}")
  set(source "${ARG_OUTPUT_DIR}/${source_name}")
  set(depfile "${ARG_OUTPUT_DIR}/${model}.d")
  set(depfile_args)
  if(CMAKE_GENERATOR MATCHES "Ninja" OR CMAKE_VERSION VERSION_GREATER_EQUAL 3.20)
    set(depfile_args DEPFILE "${depfile}")
  endif()
  add_custom_command(
    OUTPUT "${header}" "${source}"
    COMMAND "${DAGC}" compile "${model_file}" -o "${ARG_OUTPUT_DIR}"
            --namespace "${ARG_NAMESPACE}" --depfile "${depfile}" ${ARG_OPTIONS}
    DEPENDS "${model_file}" "${DAGC}"
    ${depfile_args}
    COMMENT "dagc: ${model} (${ARG_MODEL}) -> ${header_name}, ${source_name}"
    VERBATIM)
  add_library(${target} STATIC "${source}" "${header}")
  if(DAGC_MODEL_COMPILE_OPTIONS)
    target_compile_options(${target} PRIVATE ${DAGC_MODEL_COMPILE_OPTIONS})
  endif()
  target_include_directories(${target} PUBLIC "${ARG_OUTPUT_DIR}")
  target_compile_features(${target} PUBLIC cxx_std_17)
  set_target_properties(${target} PROPERTIES
    POSITION_INDEPENDENT_CODE ON
    DAGC_MODEL_NAME "${model}"
    DAGC_MODEL_STRUCT "${struct}"
    DAGC_MODEL_HEADER "${header}"
    DAGC_MODEL_NAMESPACE "${ARG_NAMESPACE}")
  if(ARG_PYTHON)
    if(NOT DAGC_SHIM_DIR)
      message(FATAL_ERROR "dagc_add_model(${target} PYTHON): dagc's model_shim.cc not "
                          "found (set DAGC_SHIM_DIR)")
    endif()
    add_library(${target}_python MODULE "${DAGC_SHIM_DIR}/model_shim.cc")
    target_link_libraries(${target}_python PRIVATE ${target})
    target_include_directories(${target}_python PRIVATE "${DAGC_SHIM_DIR}")
    target_compile_definitions(${target}_python PRIVATE
      "DAGC_MODEL_HEADER=\"${header_name}\"" "DAGC_MODEL_STRUCT=${ARG_NAMESPACE}::${struct}")
    set_target_properties(${target}_python PROPERTIES
      PREFIX "lib" OUTPUT_NAME "${model}" SUFFIX ".so"
      LIBRARY_OUTPUT_DIRECTORY "${ARG_OUTPUT_DIR}"
      CXX_VISIBILITY_PRESET hidden)
  endif()
endfunction()

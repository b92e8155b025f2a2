# dagc_add_model(<target> MODEL <file.dag> [NAMESPACE <ns>] [OUTPUT_DIR <dir>]
#                [OPTIONS <dagc compile option>...])
#
# Compiles a .dag model with `dagc compile` into <dir>/<model>.h and <dir>/<model>.cc
# (<model> is the name on the file's `model` line; <dir> defaults to
# ${CMAKE_CURRENT_BINARY_DIR}/dagc/<target>) and builds them into the static library
# <target>. Linking <target> gives `#include "<model>.h"` and the struct
# <ns>::<CamelCaseModel> (default namespace dag_models); see spec/generated-api.md.
# OPTIONS are passed on to `dagc compile` (e.g. `--stream-bytes 0`, spec/cli.md).
#
# The code is regenerated exactly when one of its inputs changes: dagc writes a depfile
# listing the model, its imports, meshes and weight files, and dagc's own sources and
# templates. Renaming the model (its `model` line) re-runs CMake.
#
# The compiler is ${DAGC}: set it (-DDAGC=/path/to/.venv/bin/dagc) or have `dagc` on
# PATH. From another project:
#   include(/path/to/dagc/cmake/DagcModel.cmake)
#   dagc_add_model(face_model MODEL models/face.dag NAMESPACE my_app)
#   target_link_libraries(my_tracker PRIVATE face_model)

if(NOT DAGC)
  find_program(DAGC dagc)
endif()
if(POLICY CMP0116)
  cmake_policy(SET CMP0116 NEW)  # depfile paths are absolute either way
endif()

function(dagc_add_model target)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "MODEL;NAMESPACE;OUTPUT_DIR" "OPTIONS")
  if(ARG_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "dagc_add_model: unknown arguments: ${ARG_UNPARSED_ARGUMENTS}")
  endif()
  if(NOT ARG_MODEL)
    message(FATAL_ERROR "dagc_add_model(${target}): MODEL <file.dag> is required")
  endif()
  if(NOT DAGC)
    message(FATAL_ERROR "dagc_add_model(${target}): dagc not found; set -DDAGC=<path>")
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

  # The generated files are named after the model's `model` line.
  file(STRINGS "${model_file}" model_lines REGEX "^[ \t]*model[ \t]+[A-Za-z_][A-Za-z0-9_]*[ \t]*;")
  if(NOT model_lines)
    message(FATAL_ERROR "dagc_add_model(${target}): ${model_file} has no `model <name>;` line")
  endif()
  list(GET model_lines 0 model_line)
  string(REGEX REPLACE "^[ \t]*model[ \t]+([A-Za-z_][A-Za-z0-9_]*).*$" "\\1" model "${model_line}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${model_file}")

  set(header "${ARG_OUTPUT_DIR}/${model}.h")
  set(source "${ARG_OUTPUT_DIR}/${model}.cc")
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
    COMMENT "dagc: ${model} (${ARG_MODEL}) -> ${model}.h, ${model}.cc"
    VERBATIM)
  add_library(${target} STATIC "${source}" "${header}")
  target_include_directories(${target} PUBLIC "${ARG_OUTPUT_DIR}")
  target_compile_features(${target} PUBLIC cxx_std_17)
  set_target_properties(${target} PROPERTIES
    POSITION_INDEPENDENT_CODE ON
    DAGC_MODEL_NAME "${model}"
    DAGC_MODEL_HEADER "${header}"
    DAGC_MODEL_NAMESPACE "${ARG_NAMESPACE}")
endfunction()

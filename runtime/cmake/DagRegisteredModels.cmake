# dag_add_registered_models(<target> MODELS <a.dag> [<b.dag> ...] [NAMESPACE <ns>])
#
# Compiles each model with dagc_add_model (cmake/DagcModel.cmake) and makes <target>,
# an OBJECT library holding one DAG_REGISTER_MODEL line per model: a program that
# links <target> can pick any of these models by its `model` name at run time
# (dag::LoadModel("face"), `--model face`). An OBJECT library keeps the registrations,
# which a static library would let the linker drop. The models' names and structs are
# the ones dagc_add_model got from dagc. The property DAG_MODEL_LIBRARIES of <target>
# lists the models' libraries (one dagc_add_model target per model).
function(dag_add_registered_models target)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "NAMESPACE" "MODELS")
  if(NOT COMMAND dagc_add_model)
    message(FATAL_ERROR "dag_add_registered_models: dagc_add_model is not defined "
                        "(include cmake/DagcModel.cmake first)")
  endif()
  if(NOT ARG_NAMESPACE)
    set(ARG_NAMESPACE dag_models)
  endif()
  set(libs)
  set(source "// Written by dag_add_registered_models(${target}): the models by name.\n")
  string(APPEND source "#include \"dag/registry.h\"\n")
  foreach(model_file IN LISTS ARG_MODELS)
    get_filename_component(stem ${model_file} NAME_WE)
    set(lib ${target}_${stem})
    dagc_add_model(${lib} MODEL ${model_file} NAMESPACE ${ARG_NAMESPACE})
    get_target_property(model ${lib} DAGC_MODEL_NAME)
    get_target_property(struct ${lib} DAGC_MODEL_STRUCT)
    get_target_property(header ${lib} DAGC_MODEL_HEADER)
    string(APPEND source "#include \"${header}\"\n")
    string(APPEND source "DAG_REGISTER_MODEL(${model}, ${ARG_NAMESPACE}::${struct});\n")
    list(APPEND libs ${lib})
  endforeach()
  set(registry_source ${CMAKE_CURRENT_BINARY_DIR}/${target}_registry.cc)
  file(CONFIGURE OUTPUT ${registry_source} CONTENT "${source}")
  add_library(${target} OBJECT ${registry_source})
  target_link_libraries(${target} PUBLIC dagc::core ${libs})
  # The models' own libraries, for whoever needs one model's code without compiling it
  # again (tests/generated checks these very libraries).
  set_property(TARGET ${target} PROPERTY DAG_MODEL_LIBRARIES ${libs})
endfunction()

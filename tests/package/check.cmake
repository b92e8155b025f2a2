# Installs the build into a fresh prefix, then configures, builds and runs the outside
# project (tests/package/outside) against it, as another project would use dagc.
#   cmake -DBUILD=<dagc build> -DSOURCE=<outside> -DWORK=<scratch dir> -DDAGC=<dagc>
#         -DGENERATOR=<generator> [-DLAUNCHER=<ccache>] -P check.cmake
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK})
run("cmake --install" ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
foreach(installed include/dag/model.h lib/cmake/dagc/dagcConfig.cmake)
  if(NOT EXISTS ${WORK}/prefix/${installed})
    message(FATAL_ERROR "the install has no ${installed}")
  endif()
endforeach()
set(launcher)
if(LAUNCHER)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
endif()
run("configuring the outside project" ${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build
    -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${WORK}/prefix
    -DDAGC=${DAGC} ${launcher})
run("building the outside project" ${CMAKE_COMMAND} --build ${WORK}/build)
foreach(program outside_eval outside_fit)
  run(${program} ${WORK}/build/${program})
  message(STATUS "${out}")
endforeach()

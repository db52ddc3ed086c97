# Builds and runs the consumer project against prescient in one of the supported ways.
# Arguments: -DMODE=find_package|add_subdirectory|fetchcontent -DSOURCE_DIR=<prescient source>
#            -DBUILD_DIR=<prescient build> -DWORK_DIR=<scratch> -DCXX=<compiler>
file(REMOVE_RECURSE ${WORK_DIR})
if(MODE STREQUAL "find_package")
  execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
                  RESULT_VARIABLE rc OUTPUT_QUIET)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "cmake --install failed (${rc})")
  endif()
endif()
foreach(mode ${MODE})
  set(b ${WORK_DIR}/${mode})
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/consumer -B ${b} -DMODE=${mode}
                          -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DPRESCIENT_SOURCE_DIR=${SOURCE_DIR}
                          -DCMAKE_CXX_COMPILER=${CXX}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${mode}: configure failed\n${out}\n${err}")
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${b} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${mode}: build failed\n${out}\n${err}")
  endif()
  execute_process(COMMAND ${b}/consumer RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${mode}: consumer returned ${rc}")
  endif()
  message(STATUS "${mode}: ok")
endforeach()
file(REMOVE_RECURSE ${WORK_DIR})

# Runs TOOL twice, with ARGS_A and with ARGS_B ('!'-separated), and passes only if both exit 0
# and print the same lines on stdout, once the lines matching IGNORE (a regular expression,
# e.g. timings) are left out of both.
cmake_minimum_required(VERSION 3.16)
foreach(run A B)
  string(REPLACE "!" ";" args "${ARGS_${run}}")
  execute_process(COMMAND ${TOOL} ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "run ${run} (${ARGS_${run}}) exited with ${rc}:\n${err}")
  endif()
  string(REPLACE ";" "<semicolon>" out "${out}")  # a list separator in the output would split a line
  string(REPLACE "\n" ";" lines "${out}")
  list(FILTER lines EXCLUDE REGEX "${IGNORE}")
  set(kept_${run} "${lines}")
endforeach()
if(NOT kept_A STREQUAL kept_B)
  string(REPLACE ";" "\n" a "${kept_A}")
  string(REPLACE ";" "\n" b "${kept_B}")
  message(FATAL_ERROR "the two runs differ.\nrun A (${ARGS_A}):\n${a}\nrun B (${ARGS_B}):\n${b}")
endif()
list(LENGTH kept_A n)
message(STATUS "${n} lines alike")

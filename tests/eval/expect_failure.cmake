# Runs TOOL with ARGS ('!'-separated) and passes only if it exits non-zero, prints nothing on
# stdout and its stderr matches EXPECT.
string(REPLACE "!" ";" args "${ARGS}")
execute_process(COMMAND ${TOOL} ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "expected a failure, got exit 0 and:\n${out}")
endif()
if(NOT err MATCHES "${EXPECT}")
  message(FATAL_ERROR "stderr does not match '${EXPECT}':\n${err}")
endif()
if(NOT out STREQUAL "")
  message(FATAL_ERROR "stdout must stay empty on error, got:\n${out}")
endif()

# Runs TOOL with ARGS ('!'-separated, e.g. --help) and passes only if it exits 0, prints its
# usage on stdout (matching EXPECT) and nothing on stderr.
string(REPLACE "!" ";" args "${ARGS}")
execute_process(COMMAND ${TOOL} ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "expected exit 0, got ${rc}:\n${err}")
endif()
if(NOT out MATCHES "${EXPECT}")
  message(FATAL_ERROR "stdout does not match '${EXPECT}':\n${out}")
endif()
if(NOT err STREQUAL "")
  message(FATAL_ERROR "stderr must stay empty, got:\n${err}")
endif()

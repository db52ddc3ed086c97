# A tool that runs out of memory says so and what to try, with exit code 1, instead of printing
# "std::bad_alloc" alone (TOOL, WORK = a scratch folder, ARGS = '!'-separated arguments, @DATA@
# for the data folder, EXPECT = what stderr must match). Writes a data set of 2 tasks x 3 demos
# of 3 000 signals x 12 samples and runs TOOL under `ulimit -v` of 400 MB, far below what models
# of 3 000 signals x 100 basis functions need.
file(REMOVE_RECURSE ${WORK})
set(header "t")
foreach(s RANGE 1 3000)
  string(APPEND header ",s${s}")
endforeach()
foreach(task a b)
  foreach(demo 1 2 3)
    set(text "${header}\n")
    foreach(k RANGE 0 11)
      math(EXPR v "(${k} + ${demo}) % 5")
      string(REPEAT ",${v}" 3000 values)
      string(APPEND text "${k}.${demo}${values}\n")  # seconds
    endforeach()
    file(WRITE ${WORK}/wide/${task}/demo${demo}.csv "${text}")
  endforeach()
endforeach()
string(REPLACE "!" " " args "${ARGS}")
string(REPLACE "@DATA@" "${WORK}/wide" args "${args}")
# expect_failure.cmake checks the exit code, stderr and an empty stdout.
set(ARGS "-c!ulimit -v 400000 && exec \"${TOOL}\" ${args}")
set(TOOL sh)
set(EXIT 1)
include(${CMAKE_CURRENT_LIST_DIR}/expect_failure.cmake)

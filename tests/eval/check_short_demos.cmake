# `prescient-eval table1` on demos that end before a cut (TOOL, DATA = tests/data/tiny, WORK = a
# scratch folder). The demos are cut to their first 40 samples (0.78 s at 50 Hz) here.
# 1. Test demos of which one ends before 1 s: that trial's recognition figure is null, the mean is
#    the other trial's alone, "scored" counts 1, 2, 2, and stderr says so.
# 2. Training demos that all end before 1 s, with --prediction-shrinkage auto: the folds score the
#    1/4 and 1/2 cuts only; the reported value is the candidate with the smallest mean of those.
include(${CMAKE_CURRENT_LIST_DIR}/fold_choice.cmake)
file(REMOVE_RECURSE ${WORK})
foreach(task task0 task1 task2)
  foreach(i 1 2 3 4 5)
    file(STRINGS ${DATA}/${task}/demo${i}.csv lines)
    list(SUBLIST lines 0 41 head)  # the header and 40 samples
    list(JOIN head "\n" text)
    file(WRITE ${WORK}/short/${task}/demo${i}.csv "${text}\n")
  endforeach()
endforeach()
file(COPY ${WORK}/short/task0/demo1.csv DESTINATION ${WORK}/mixed/task0)
file(COPY ${DATA}/task1/demo1.csv DESTINATION ${WORK}/mixed/task1)

# require(MESSAGE CONDITION...): fails with MESSAGE unless CONDITION holds.
macro(require what)
  if(NOT (${ARGN}))
    message(FATAL_ERROR "${what}")
  endif()
endmacro()

# 1.
execute_process(COMMAND ${TOOL} table1 --train ${DATA} --test ${WORK}/mixed --per-trial
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
require("mixed run failed: ${err}" rc EQUAL 0)
string(JSON first TYPE "${out}" per_trial 0 recognition)
require("the short demo's recognition figure is ${first}, expected null" first STREQUAL NULL)
string(JSON mean GET "${out}" recognition)
string(JSON second GET "${out}" per_trial 1 recognition)
require("recognition mean ${mean}, expected the one scored trial's ${second}" mean STREQUAL second)
foreach(pair "recognition;1" "quarter;2" "half;2")
  list(GET pair 0 cut)
  list(GET pair 1 want)
  string(JSON n GET "${out}" scored ${cut})
  require("scored ${cut}: ${n}, expected ${want}" n EQUAL want)
endforeach()
string(FIND "${err}" "1 of 2 at 1 s, 0 at 1/4, 0 at 1/2" at)
require("stderr does not say which cuts were left out: ${err}" at GREATER -1)

# 2.
execute_process(COMMAND ${TOOL} table1 --train ${WORK}/short --test ${WORK}/short --train-demos 1-4 --test-demos 5-5
                        --prediction-shrinkage auto
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
require("short run failed: ${err}" rc EQUAL 0)
string(JSON type TYPE "${out}" recognition)
require("recognition is ${type} with every demo shorter than 1 s, expected null" type STREQUAL NULL)
string(JSON value GET "${out}" prediction_shrinkage)
string(JSON n LENGTH "${out}" shrinkage_selection)
math(EXPR last "${n} - 1")
foreach(i RANGE ${last})
  string(JSON type TYPE "${out}" shrinkage_selection ${i} recognition)
  require("candidate ${i}: the folds scored the 1 s cut of demos shorter than 1 s" type STREQUAL NULL)
endforeach()
smallest_candidate("${out}" shrinkage best_value quarter half)
require("reported shrinkage ${value}, but the smallest leave-one-out error is at ${best_value}" best_value STREQUAL value)
message(STATUS "short demos: unscored cuts are null and left out of the means and of the folds' choice")

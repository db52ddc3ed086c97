# Runs icub_prescient --xsens on the recorded Xsens segment poses DATA (put-aside-box) and checks
# its JSON: the 4 recordings after the first 6 teleoperated, no QP failure, no allocation in the
# control loops, and with the prediction the reference closer to the operator's command than the
# delayed command is (Table 2 protocol: hands, CoM, waist, postures), and the operator's view of
# the hands closer too, and the predictor's timeline in order (below). Prints PRESCIENT_SKIP
# (the test is then reported as skipped) when DATA is absent.
if(NOT IS_DIRECTORY "${DATA}")
  message("PRESCIENT_SKIP: recorded data not found at ${DATA}")
  return()
endif()
execute_process(COMMAND ${TOOL} --xsens ${DATA} --json --delay 0.75 --out ${OUT}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "icub_prescient --xsens failed (${rc}):\n${err}")
endif()
message("${out}")
foreach(key qp_failures allocations)
  string(JSON v GET "${out}" ${key})
  if(NOT v EQUAL 0)
    message(FATAL_ERROR "${key} is ${v}, expected 0")
  endif()
endforeach()
string(JSON trials GET "${out}" trials)
string(JSON train GET "${out}" train_demos)
if(NOT trials EQUAL 4 OR NOT train EQUAL 6)
  message(FATAL_ERROR "expected 4 trials after 6 training recordings, got ${trials} and ${train}")
endif()
foreach(path "table2_protocol;hands_cm" "table2_protocol;com_cm" "table2_protocol;waist_cm" "table2_protocol;joints_rad" "hands_cm")
  string(JSON c GET "${out}" ${path} compensation)
  string(JSON n GET "${out}" ${path} no_compensation)
  if(NOT c LESS n)
    message(FATAL_ERROR "${path}: with compensation ${c}, not below the ${n} without")
  endif()
endforeach()
# The predictor's timeline: every trial predicts, and the moments come in order (the first
# packet, then the anticipation; the decision before the end of the ramp), within the trial.
string(JSON reached GET "${out}" timeline_s trials_predicting)
if(NOT reached EQUAL trials)
  message(FATAL_ERROR "timeline_s: ${reached} of ${trials} trials predicted")
endif()
foreach(key first_packet anticipating decided predicting)
  string(JSON ${key} GET "${out}" timeline_s ${key})
  if(${key} LESS 0 OR ${key} GREATER 10)
    message(FATAL_ERROR "timeline_s: ${key} at ${${key}} s")
  endif()
endforeach()
if(anticipating LESS first_packet OR predicting LESS anticipating OR predicting LESS decided)
  message(FATAL_ERROR "timeline_s out of order: first packet ${first_packet}, anticipating ${anticipating}, decided ${decided}, predicting ${predicting}")
endif()

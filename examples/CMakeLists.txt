# The main demo: prescient teleoperation of a kinematic iCub (README's first command).
add_executable(icub_prescient icub/icub_prescient.cpp)
target_link_libraries(icub_prescient PRIVATE prescient::prescient prescient_dev_flags)

add_executable(promp_predict promp_predict.cpp)
target_compile_definitions(promp_predict PRIVATE PRESCIENT_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(promp_predict PRIVATE prescient::prescient prescient_dev_flags)

# The prescient predictor in a control loop, on a folder of demonstrations (README).
add_executable(predictor_loop predictor_loop.cpp)
target_compile_definitions(predictor_loop PRIVATE PRESCIENT_TINY_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/tiny")
target_link_libraries(predictor_loop PRIVATE prescient::prescient prescient_dev_flags)

# The Table 1 / Table 2 evaluation tool.
add_executable(prescient-eval eval/prescient_eval.cpp)
target_link_libraries(prescient-eval PRIVATE prescient::prescient prescient_dev_flags)

if(PRESCIENT_BUILD_TESTS)
  # The evaluation tool on a tiny synthetic data set: one JSON object on success, a clear error
  # on stderr and a non-zero exit on bad input.
  set(tiny ${PROJECT_SOURCE_DIR}/tests/data/tiny)
  set(num "[0-9.e+-]+")
  set(table1_json "^{\"no_obs\": ${num}, \"recognition\": ${num}, \"quarter\": ${num}, \"half\": ${num}, \"recognized\": 3, \"trials\": 3}\n$")
  set(table2_json "^{\"compensation\": ${num}, \"no_compensation\": ${num}, \"ratio\": ${num}, \"trials\": 3}\n$")
  add_test(NAME eval.table1_json COMMAND prescient-eval table1 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5)
  add_test(NAME eval.table2_json COMMAND prescient-eval table2 --train ${tiny} --test ${tiny} --signals y,x
           --train-demos 1-4 --test-demos 5-5 --delay 0.3 --jitter 0.12 --seed 4)
  # The same with the duration by the marginal likelihood, and by the fit alone.
  add_test(NAME eval.likelihood_timing_json COMMAND prescient-eval table1 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --timing likelihood)
  add_test(NAME eval.fit_timing_json COMMAND prescient-eval table2 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --delay 0.3 --jitter 0.12 --seed 4 --timing fit)
  # With the amplitude variability on.
  add_test(NAME eval.amplitude_json COMMAND prescient-eval table1 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --amplitude-sigma 0.1)
  # The basis width and the prediction's shrinkage chosen on the training demos (leave-one-out):
  # the smallest candidate, and the same table as the value given explicitly. 3 tasks x 4
  # training demos = 12 trials.
  add_test(NAME eval.auto_width COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:prescient-eval> -DDATA=${tiny}
           -DTRIALS=12 -DOPTION=--basis-width -DKEY=basis_width -DSEL=width -DCOUNT=4
           -P ${PROJECT_SOURCE_DIR}/tests/eval/check_auto_choice.cmake)
  add_test(NAME eval.auto_shrinkage COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:prescient-eval> -DDATA=${tiny}
           -DTRIALS=12 -DOPTION=--prediction-shrinkage -DKEY=prediction_shrinkage -DSEL=shrinkage -DCOUNT=6
           -P ${PROJECT_SOURCE_DIR}/tests/eval/check_auto_choice.cmake)
  add_test(NAME eval.auto_continuation COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:prescient-eval> -DDATA=${tiny}
           -DTRIALS=12 -DOPTION=--continuation-weight -DKEY=continuation_weight -DSEL=continuation -DCOUNT=6
           -P ${PROJECT_SOURCE_DIR}/tests/eval/check_auto_choice.cmake)
  # Demos that end before a cut: the cut is not scored there (null), and left out of the means.
  add_test(NAME eval.short_demos COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:prescient-eval> -DDATA=${tiny}
           -DWORK=${CMAKE_CURRENT_BINARY_DIR}/short_demos_test -P ${PROJECT_SOURCE_DIR}/tests/eval/check_short_demos.cmake)
  # A wide basis under the condition limit.
  add_test(NAME eval.wide_basis_json COMMAND prescient-eval table1 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --bases 12 --basis-width 0.2)
  # Writing the predictions (their content: tests/eval/test_eval_outputs.cpp) leaves the JSON as it is.
  add_test(NAME eval.predictions_json COMMAND prescient-eval table1 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --predictions ${CMAKE_CURRENT_BINARY_DIR}/predictions_test)
  set_tests_properties(eval.table1_json eval.likelihood_timing_json eval.amplitude_json eval.wide_basis_json
                       eval.predictions_json PROPERTIES PASS_REGULAR_EXPRESSION "${table1_json}")
  # A forward delay above the receiver's default limit of 30 s still delivers every packet.
  add_test(NAME eval.long_delay_json COMMAND prescient-eval table2 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --delay 40 --jitter 0.1 --seed 1)
  # The paper's method in the predictor (PaperPredictorParts, PredictorSettings::paper()).
  add_test(NAME eval.paper_table2_json COMMAND prescient-eval table2 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --delay 0.3 --jitter 0.12 --seed 4 --method paper)
  set_tests_properties(eval.table2_json eval.fit_timing_json eval.long_delay_json eval.paper_table2_json
                       PROPERTIES PASS_REGULAR_EXPRESSION "${table2_json}")
  # Test demos that are also training demos (one folder, overlapping lists): a warning, and the run.
  add_test(NAME eval.in_sample_warning COMMAND prescient-eval table1 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 4-5)
  set_tests_properties(eval.in_sample_warning PROPERTIES PASS_REGULAR_EXPRESSION
    "warning: 3 of the 6 test demonstrations are also training demonstrations .first: [^)]*task0/demo4.csv.: their figures are in-sample")
  add_test(NAME eval.no_in_sample_warning COMMAND prescient-eval table1 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5)
  set_tests_properties(eval.no_in_sample_warning PROPERTIES FAIL_REGULAR_EXPRESSION "warning")
  # A demonstration in milliseconds among ones in seconds is learned when asked for.
  add_test(NAME eval.duration_ratio_inf COMMAND prescient-eval table1 --train ${PROJECT_SOURCE_DIR}/tests/data/tiny_units
           --test ${PROJECT_SOURCE_DIR}/tests/data/tiny_units --train-demos 1-3 --test-demos 1 --max-duration-ratio inf)
  set_tests_properties(eval.duration_ratio_inf PROPERTIES PASS_REGULAR_EXPRESSION "\"trials\": 1")
  # No delay: the reference is the newest sample (to rounding), there is nothing to compensate,
  # and the ratio is undefined (null), not 0.
  add_test(NAME eval.zero_delay_ratio COMMAND prescient-eval table2 --train ${tiny} --test ${tiny}
           --train-demos 1-4 --test-demos 5-5 --delay 0 --jitter 0 --seed 1)
  set_tests_properties(eval.zero_delay_ratio PROPERTIES PASS_REGULAR_EXPRESSION
    "^{\"compensation\": (0|[0-9.]+e-(1[3-9]|[2-9][0-9]|[1-9][0-9][0-9])), \"no_compensation\": 0, \"ratio\": null, \"trials\": 3}\n$")
  # The control-loop example on the tiny set: every task recognised, and every trial's error
  # with the predictor below the delayed command's.
  add_test(NAME example.predictor_loop COMMAND predictor_loop)
  set_tests_properties(example.predictor_loop PROPERTIES
    PASS_REGULAR_EXPRESSION "\n3 of 3 recognised, mean ratio 0\\.[0-9]+ " FAIL_REGULAR_EXPRESSION "ratio [1-9]")
  # No delay: every reference equals what the operator does now, and there is no ratio to give.
  add_test(NAME example.predictor_loop_no_delay COMMAND predictor_loop --delay 0)
  set_tests_properties(example.predictor_loop_no_delay PROPERTIES
    PASS_REGULAR_EXPRESSION "\n3 of 3 recognised, no ratio \\(nothing delayed\\) "
    FAIL_REGULAR_EXPRESSION "ratio [0-9];now: ([1-9]|0\\.)[0-9.]*(e[+]?[0-9]+|e-0?[0-9]|e-1[0-2])? with the predictor")
  # Unsynchronised clocks: the operator's 100 s behind and 50 ppm slow, the offset estimated.
  add_test(NAME example.predictor_loop_clocks COMMAND predictor_loop --clock-offset 100 --clock-drift 50)
  set_tests_properties(example.predictor_loop_clocks PROPERTIES
    PASS_REGULAR_EXPRESSION "\n3 of 3 recognised, mean ratio 0\\.[0-9]+ [^\n]*\noperator clock 100 s behind, 50 ppm slow: the offset's error [0-9]?[0-9]\\.[0-9] ms on average"
    FAIL_REGULAR_EXPRESSION "ratio [1-9]")
  # On the wall clock, on two threads (a network thread and the control thread, through a
  # PacketQueue): every task recognised, every trial's ratio below 0.5 (the simulated loop's are
  # 0.25 to 0.35), no packet refused by the queue (a period missed on a loaded machine is no failure).
  add_test(NAME example.predictor_loop_real_time COMMAND predictor_loop --real-time)
  set_tests_properties(example.predictor_loop_real_time PROPERTIES
    PASS_REGULAR_EXPRESSION "\n3 of 3 recognised, mean ratio 0\\.[0-4][0-9]* [^\n]*\nreceive [^\n]*\nreal time: [^\n]* [0-9]+ of [0-9]+ periods missed; the queue refused 0 packets\n$"
    FAIL_REGULAR_EXPRESSION "ratio (0\\.[5-9]|[1-9])")
  # A task set saved (--save-models) and loaded (--models), as a robot loads it at start-up: the
  # same output as learning it in the same run, timings aside; a file of other signals is refused.
  set(saved_tasks ${CMAKE_CURRENT_BINARY_DIR}/predictor_loop_tasks.txt)
  add_test(NAME example.predictor_loop_save_models COMMAND predictor_loop --save-models ${saved_tasks})
  set_tests_properties(example.predictor_loop_save_models PROPERTIES FIXTURES_SETUP saved_tasks
    PASS_REGULAR_EXPRESSION "^task set saved to [^\n]*\n.*\n3 of 3 recognised")
  add_test(NAME example.predictor_loop_models
           COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:predictor_loop> "-DARGS_A=--delay!0.5" "-DARGS_B=--delay!0.5!--models!${saved_tasks}"
           "-DIGNORE=^receive [+] tick: " -P ${PROJECT_SOURCE_DIR}/tests/eval/compare_outputs.cmake)
  set_tests_properties(example.predictor_loop_models PROPERTIES FIXTURES_REQUIRED saved_tasks)
  add_test(NAME predictor_loop.error.models_signals
           COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:predictor_loop> "-DARGS=--models!${saved_tasks}!--signals!y"
           "-DEXPECT=--models [^:]*: its signals are 'x', 'y', the data's 'y'" -P ${PROJECT_SOURCE_DIR}/tests/eval/expect_failure.cmake)
  set_tests_properties(predictor_loop.error.models_signals PROPERTIES FIXTURES_REQUIRED saved_tasks)
  # The task set prescient-eval learns from demos 1-4 (--save-models) is the one predictor_loop
  # learns when it holds demo 5 out: loaded, the same output, timings aside.
  set(eval_tasks ${CMAKE_CURRENT_BINARY_DIR}/eval_tasks.txt)
  add_test(NAME eval.save_models COMMAND prescient-eval table1 --train ${tiny} --test ${tiny} --train-demos 1-4 --test-demos 5
           --save-models ${eval_tasks})
  set_tests_properties(eval.save_models PROPERTIES FIXTURES_SETUP eval_tasks PASS_REGULAR_EXPRESSION "${table1_json}")
  add_test(NAME example.predictor_loop_eval_models
           COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:predictor_loop> "-DARGS_A=" "-DARGS_B=--models!${eval_tasks}"
           "-DIGNORE=^receive [+] tick: " -P ${PROJECT_SOURCE_DIR}/tests/eval/compare_outputs.cmake)
  set_tests_properties(example.predictor_loop_eval_models PROPERTIES FIXTURES_REQUIRED eval_tasks)
  add_test(NAME eval.save_models_same_file COMMAND ${CMAKE_COMMAND} -E compare_files ${eval_tasks} ${saved_tasks})
  set_tests_properties(eval.save_models_same_file PROPERTIES FIXTURES_REQUIRED "eval_tasks;saved_tasks")
  # The main demo, shortened: its JSON, no QP failure and no allocation in the control loops.
  set(pair "{\"compensation\": ${num}, \"no_compensation\": ${num}}")
  set(peaks "{\"robot\": ${pair}, \"reference\": ${pair}, \"operator\": ${num}}")
  add_test(NAME demo.icub_json COMMAND icub_prescient --json --trials 2 --delay 0.5 --train-demos 3 --out ${CMAKE_CURRENT_BINARY_DIR}/demo_test_out)
  set_tests_properties(demo.icub_json PROPERTIES PASS_REGULAR_EXPRESSION
    "^{\"delay_s\": 0.5, \"jitter_s\": 0.2, \"hands_cm\": ${pair}, \"com_cm\": ${pair}, \"waist_cm\": ${pair}, \"joints_rad\": ${pair}, \"hands_first_round_trip_cm\": ${num}, \"timeline_s\": {\"first_packet\": ${num}, \"anticipating\": ${num}, \"decided\": ${num}, \"predicting\": ${num}, \"trials_predicting\": [0-9]+}, \"tracking_without_delay\": {[^}]*}, \"table2_protocol\": {\"hands_cm\": ${pair}, \"com_cm\": ${pair}, \"waist_cm\": ${pair}, \"joints_rad\": ${pair}}, \"smoothness\": {\"hands_peak_speed_m_s\": ${peaks}, \"hands_peak_accel_m_s2\": ${peaks}, \"joints_peak_accel_rad_s2\": ${pair}, \"velocity_bound_share\": ${pair}, \"acceleration_reversal_share\": ${pair}}, \"tick_mean_us\": ${num}, \"tick_p99_us\": ${num}, \"qp_failures\": 0, \"allocations\": 0, \"trials\": 2, \"train_demos\": 3}\n$")
  # The paper's method in the same demo (PaperPredictorParts): the same JSON, no QP failure, no allocation.
  add_test(NAME demo.paper_json COMMAND icub_prescient --json --trials 2 --delay 0.5 --train-demos 3 --method paper
           --out ${CMAKE_CURRENT_BINARY_DIR}/demo_paper_out)
  get_test_property(demo.icub_json PASS_REGULAR_EXPRESSION demo_json)
  set_tests_properties(demo.paper_json PROPERTIES PASS_REGULAR_EXPRESSION "${demo_json}")
  # Its per-task tracking CSV: 11 tasks x 3 training demonstrations.
  add_test(NAME demo.tracking_csv COMMAND ${CMAKE_COMMAND} -DCSV=${CMAKE_CURRENT_BINARY_DIR}/demo_test_out/tracking_error.csv
           -DROWS=33 -P ${PROJECT_SOURCE_DIR}/tests/eval/check_tracking_csv.cmake)
  # Its traces of trial 0: the predictor's mode per tick, with the predictor and without.
  add_test(NAME demo.trace_csv COMMAND ${CMAKE_COMMAND} -DCSV=${CMAKE_CURRENT_BINARY_DIR}/demo_test_out/trial0_compensated.csv
           -DPREDICTED=TRUE -P ${PROJECT_SOURCE_DIR}/tests/eval/check_trace_csv.cmake)
  add_test(NAME demo.trace_csv_delayed COMMAND ${CMAKE_COMMAND} -DCSV=${CMAKE_CURRENT_BINARY_DIR}/demo_test_out/trial0_delayed.csv
           -DPREDICTED=FALSE -P ${PROJECT_SOURCE_DIR}/tests/eval/check_trace_csv.cmake)
  set_tests_properties(demo.icub_json PROPERTIES FIXTURES_SETUP demo_out)
  set_tests_properties(demo.tracking_csv demo.trace_csv demo.trace_csv_delayed PROPERTIES FIXTURES_REQUIRED demo_out)
  # The demo teleoperated from the recorded Xsens segment poses (skipped where they are absent).
  add_test(NAME demo.xsens_json COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:icub_prescient>
           -DDATA=${PROJECT_SOURCE_DIR}/../shared/data/promp-putasidebox/segment_poses
           -DOUT=${CMAKE_CURRENT_BINARY_DIR}/demo_xsens_out -P ${PROJECT_SOURCE_DIR}/tests/eval/check_xsens_demo.cmake)
  set_tests_properties(demo.xsens_json PROPERTIES SKIP_REGULAR_EXPRESSION "PRESCIENT_SKIP")
  # And on small synthetic recordings written by a test program, so that --xsens runs everywhere:
  # the demo's JSON with no QP failure and no allocation, and recordings whose feet coincide
  # refused with an error naming the file.
  add_executable(write_xsens_poses ${PROJECT_SOURCE_DIR}/tests/eval/write_xsens_poses.cpp)
  target_link_libraries(write_xsens_poses PRIVATE prescient_dev_flags)
  set(xsens_poses ${CMAKE_CURRENT_BINARY_DIR}/xsens_poses)
  add_test(NAME demo.xsens_write COMMAND write_xsens_poses ${xsens_poses})
  add_test(NAME demo.xsens_write_coincident_feet COMMAND write_xsens_poses ${xsens_poses} --coincident-feet)
  set_tests_properties(demo.xsens_write demo.xsens_write_coincident_feet PROPERTIES FIXTURES_SETUP xsens_poses)
  add_test(NAME demo.xsens_synthetic_json COMMAND icub_prescient --xsens ${xsens_poses}/reach --train-demos 3 --json
           --delay 0.25 --out ${CMAKE_CURRENT_BINARY_DIR}/demo_xsens_synthetic_out)
  string(REPLACE "\"delay_s\": 0.5, \"jitter_s\": 0.2" "\"delay_s\": 0.25, \"jitter_s\": 0.1" xsens_json "${demo_json}")
  string(REPLACE "\"trials\": 2" "\"trials\": 1" xsens_json "${xsens_json}")
  set_tests_properties(demo.xsens_synthetic_json PROPERTIES FIXTURES_REQUIRED xsens_poses PASS_REGULAR_EXPRESSION "${xsens_json}")
  add_test(NAME demo.error.xsens_coincident_feet
           COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:icub_prescient>
           "-DARGS=--xsens!${xsens_poses}/put!--train-demos!3!--out!${CMAKE_CURRENT_BINARY_DIR}/demo_error_out" -DEXIT=1
           "-DEXPECT=put/demo1.csv: IcubRetargeting: the operator's first sample cannot be retargeted .a value that is not finite, or feet that coincide."
           -P ${PROJECT_SOURCE_DIR}/tests/eval/expect_failure.cmake)
  set_tests_properties(demo.error.xsens_coincident_feet PROPERTIES FIXTURES_REQUIRED xsens_poses)
  set(fail ${PROJECT_SOURCE_DIR}/tests/eval/expect_failure.cmake)
  # Bad options of the three tools: a clear error on stderr, nothing on stdout, a non-zero exit,
  # before any work. Each case: test name, tool, expected stderr, the arguments separated by '!'.
  foreach(case
      "eval.error.missing_folder|prescient-eval|does not exist|table1!--train!${tiny}/nope!--test!${tiny}"
      "eval.error.task_without_demos|prescient-eval|no .csv demonstration|table1!--train!${PROJECT_SOURCE_DIR}/tests/data/tiny_empty_task!--test!${tiny}"
      "eval.error.unknown_signal|prescient-eval|unknown signal 'z'|table1!--train!${tiny}!--test!${tiny}!--signals!x,z"
      "eval.error.signal_twice|prescient-eval|signal 'x' is selected twice|table1!--train!${tiny}!--test!${tiny}!--signals!x,y,x"
      "eval.error.negative_delay|prescient-eval|--delay and --jitter must be >= 0|table2!--train!${tiny}!--test!${tiny}!--delay!-0.5!--jitter!0.1!--seed!1"
      "eval.error.seed_fraction|prescient-eval|--seed: expected an integer from 0 to [0-9]+, got '1.5'|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1!--seed!1.5"
      "eval.error.missing_seed|prescient-eval|missing --seed|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1"
      "eval.error.unknown_command|prescient-eval|unknown command|table3!--train!${tiny}!--test!${tiny}"
      "eval.error.shrinkage_range|prescient-eval|--coupling-shrinkage: expected a value in .0, 1.|table1!--train!${tiny}!--test!${tiny}!--coupling-shrinkage!2"
      "eval.error.shrinkage_per_signal|prescient-eval|--coupling-shrinkage: needs full coupling|table1!--train!${tiny}!--test!${tiny}!--coupling!per-signal!--coupling-shrinkage!0.5"
      "eval.error.prediction_shrinkage_range|prescient-eval|--prediction-shrinkage: expected a value in .0, 1.|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1!--seed!1!--prediction-shrinkage!1.2"
      "eval.error.prediction_shrinkage_auto_paper|prescient-eval|--prediction-shrinkage: --method paper predicts with the posterior mean|table1!--train!${tiny}!--test!${tiny}!--method!paper!--prediction-shrinkage!auto"
      "eval.error.prediction_shrinkage_paper|prescient-eval|--prediction-shrinkage: --method paper predicts with the posterior mean|table1!--train!${tiny}!--test!${tiny}!--method!paper!--prediction-shrinkage!0.5"
      "eval.error.continuation_range|prescient-eval|--continuation-weight: expected a value in .0, 1.|table1!--train!${tiny}!--test!${tiny}!--continuation-weight!1.5"
      "eval.error.continuation_auto_paper|prescient-eval|--continuation-weight: --method paper predicts with the posterior mean|table1!--train!${tiny}!--test!${tiny}!--method!paper!--continuation-weight!auto"
      "eval.error.continuation_paper|prescient-eval|--continuation-weight: --method paper predicts with the posterior mean|table1!--train!${tiny}!--test!${tiny}!--method!paper!--continuation-weight!0.5"
      "eval.error.velocity_range|prescient-eval|--velocity-horizon: expected a value in .0, 10. .seconds.|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1!--seed!1!--velocity-horizon!-0.1"
      "eval.error.velocity_paper|prescient-eval|--velocity-horizon: --method paper predicts with the posterior mean|table1!--train!${tiny}!--test!${tiny}!--method!paper!--velocity-horizon!0.25"
      "eval.error.unknown_coupling|prescient-eval|--coupling: expected full or per-signal, got 'some'|table1!--train!${tiny}!--test!${tiny}!--coupling!some"
      "eval.error.timing_value|prescient-eval|--timing: expected fit, likelihood or predictive, got 'yes'|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1!--seed!1!--timing!yes"
      "eval.error.amplitude_negative|prescient-eval|--amplitude-sigma: expected a value >= 0|table1!--train!${tiny}!--test!${tiny}!--amplitude-sigma!-0.1"
      "eval.error.bases_one|prescient-eval|--bases: expected an integer from 2 to 1000|table1!--train!${tiny}!--test!${tiny}!--bases!1"
      "eval.error.basis_width_zero|prescient-eval|--basis-width: expected a value > 0|table1!--train!${tiny}!--test!${tiny}!--basis-width!0"
      "eval.error.auto_width_one_demo|prescient-eval|--basis-width auto.: no task has two training demonstrations|table1!--train!${tiny}!--test!${tiny}!--train-demos!1!--basis-width!auto"
      "eval.error.max_condition_one|prescient-eval|--max-condition: expected a value > 1, or inf|table1!--train!${tiny}!--test!${tiny}!--max-condition!1"
      "eval.error.test_demo_glitch|prescient-eval|tiny_glitch/task0/demo5.csv: sample 39 of signal 'x' is 1e.200, above|table1!--train!${tiny}!--test!${PROJECT_SOURCE_DIR}/tests/data/tiny_glitch!--train-demos!1-4"
      "eval.error.test_demo_glitch_table2|prescient-eval|tiny_glitch/task0/demo5.csv: sample 39 of signal 'x' is 1e.200, above|table2!--train!${tiny}!--test!${PROJECT_SOURCE_DIR}/tests/data/tiny_glitch!--train-demos!1-4!--delay!0.5!--jitter!0.2!--seed!1"
      "eval.error.one_demonstration|prescient-eval|--test-demos: task 'task0' has only 1 demonstration[^s]|table1!--train!${tiny}!--test!${PROJECT_SOURCE_DIR}/tests/data/tiny_glitch!--train-demos!1-4!--test-demos!2"
      "eval.error.max_duration_ratio_one|prescient-eval|--max-duration-ratio: expected a value > 1, or inf|table1!--train!${tiny}!--test!${tiny}!--max-duration-ratio!1"
      "eval.error.duration_in_ms|prescient-eval|demo3.csv: lasts 1[0-9.]+ s, [0-9.]+ times the median duration of its task's 3 demonstrations|table1!--train!${PROJECT_SOURCE_DIR}/tests/data/tiny_units!--test!${tiny}!--train-demos!1-3!--test-demos!5"
      "eval.error.missing_value|prescient-eval|--seed needs a value|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1!--seed"
      "eval.error.stray_argument|prescient-eval|unexpected argument 'extra'|table1!--train!${tiny}!--test!${tiny}!extra"
      "eval.error.not_a_number|prescient-eval|--delay: expected a number, got '0.5x'|table2!--train!${tiny}!--test!${tiny}!--delay!0.5x!--jitter!0.1!--seed!1"
      "eval.error.table2_option|prescient-eval|--seed is an option of table2 only|table1!--train!${tiny}!--test!${tiny}!--seed!1"
      "eval.error.ticks_per_unit|prescient-eval|--ticks-per-unit must be in .0, 1e6.|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1!--seed!1!--ticks-per-unit!0"
      "eval.error.jump_time_range|prescient-eval|--jump-time: expected a value in .0, 10. .seconds.|table2!--train!${tiny}!--test!${tiny}!--delay!0.5!--jitter!0.1!--seed!1!--jump-time!-0.1"
      "eval.error.jump_time_table1|prescient-eval|--jump-time is an option of table2 only|table1!--train!${tiny}!--test!${tiny}!--jump-time!0.1"
      "eval.error.timing_paper|prescient-eval|--timing: --method paper uses Eq. .10.|table1!--train!${tiny}!--test!${tiny}!--method!paper!--timing!fit"
      "demo.error.unknown_coupling|icub_prescient|--coupling: expected per-signal or full, got 'banana'|--coupling!banana"
      "demo.error.train_demos|icub_prescient|--train-demos: expected an integer from 1 to 100, got '0'|--train-demos!0"
      "demo.error.timing|icub_prescient|--timing: expected likelihood, predictive or fit, got 'exact'|--timing!exact"
      "demo.error.shrinkage_per_signal|icub_prescient|--coupling-shrinkage needs --coupling full|--coupling-shrinkage!0.5"
      "demo.error.velocity_range|icub_prescient|--velocity-horizon: expected a number from 0 to 10, got '-1'|--velocity-horizon!-1"
      "demo.error.method|icub_prescient|--method: expected prescient or paper, got 'oracle'|--method!oracle"
      "demo.error.paper_timing|icub_prescient|--method paper takes none of --timing|--method!paper!--timing!fit"
      "demo.error.continuation_range|icub_prescient|--continuation-weight: expected a number from 0 to 1, got '2'|--continuation-weight!2"
      "demo.error.trials_text|icub_prescient|--trials: expected an integer from 1 to 10000, got '5abc'|--trials!5abc"
      "demo.error.seed_negative|icub_prescient|--seed: expected an integer from 0 to 1000000, got '-3'|--seed!-3"
      "demo.error.jitter_negative|icub_prescient|--jitter: expected a number from 0 to 10, got '-1'|--jitter!-1"
      "demo.error.delay_nan|icub_prescient|--delay: expected a number from 0 to 10, got 'nan'|--delay!nan"
      "demo.error.missing_value|icub_prescient|--trials needs a value|--trials"
      "demo.error.jump_time_range|icub_prescient|--jump-time: expected a number from 0 to 10, got '11'|--jump-time!11"
      "demo.error.ramp_scale_zero|icub_prescient|--ramp-scale: expected a value > 0, got 0|--ramp-scale!0"
      "demo.error.xsens_trials|icub_prescient|--trials does not go with --xsens|--xsens!${tiny}/task0!--trials!3"
      "demo.error.xsens_missing|icub_prescient|nope: not a folder|--xsens!${tiny}/nope!--out!${CMAKE_CURRENT_BINARY_DIR}/demo_error_out"
      "demo.error.xsens_too_few|icub_prescient|task0: 5 recordings. --xsens needs more than --train-demos .6.|--xsens!${tiny}/task0!--out!${CMAKE_CURRENT_BINARY_DIR}/demo_error_out"
      "demo.error.xsens_not_poses|icub_prescient|demo1.csv: MvnSegmentPoses: 52 of the columns it needs are missing .Pelvis_px|--xsens!${tiny}/task0!--train-demos!2!--out!${CMAKE_CURRENT_BINARY_DIR}/demo_error_out"
      "eval.error.save_models_folder|prescient-eval|CMakeLists.txt/tasks.txt: cannot open for writing|table1!--train!${tiny}!--test!${tiny}!--save-models!${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt/tasks.txt"
      "eval.error.predictions_file|prescient-eval|--predictions: cannot create the folder|table1!--train!${tiny}!--test!${tiny}!--predictions!${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt/out"
      "demo.error.out_folder|icub_prescient|cannot create the output folder|--out!${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt/out"
      "predictor_loop.error.unknown_option|predictor_loop|unknown option --speed|--speed!2"
      "predictor_loop.error.test_demo|predictor_loop|--test-demo 9: task 'task0' has 5|--test-demo!9"
      "predictor_loop.error.clock_drift|predictor_loop|--clock-drift: expected a number from -1000 to 1000, got '5000'|--clock-drift!5000"
      "predictor_loop.error.empty_signal|predictor_loop|--signals: empty name in 'x,'|--signals!x,"
      "predictor_loop.error.ticks_per_unit|predictor_loop|--ticks-per-unit: expected a number above 0, got '0'|--ticks-per-unit!0"
      "eval.error.empty_signal|prescient-eval|--signals: empty name in .x,,y.*usage:|table1!--train!${tiny}!--test!${tiny}!--signals!x,,y"
      "predictor_loop.error.missing_folder|predictor_loop|does not exist|--data!${tiny}/nope"
      "predictor_loop.error.missing_models|predictor_loop|nope.txt: cannot open task set file|--models!${tiny}/nope.txt"
      "predictor_loop.error.not_a_task_set|predictor_loop|demo1.csv:1: not a prescient task set file|--models!${tiny}/task0/demo1.csv"
      "promp_predict.error.train_text|promp_predict|--train: expected an integer from 1 to 100000, got 'abc'|--train!abc"
      "promp_predict.error.train_zero|promp_predict|--train: expected an integer from 1 to 100000, got '0'|--train!0"
      "promp_predict.error.missing_value|promp_predict|--data needs a value|--data"
      "promp_predict.error.missing_folder|promp_predict|nope: not a folder|--data!${tiny}/nope")
    string(REPLACE "|" ";" parts "${case}")
    list(GET parts 0 name)
    list(GET parts 1 tool)
    list(GET parts 2 expect)
    list(GET parts 3 args)
    add_test(NAME ${name}
             COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:${tool}> "-DARGS=${args}" "-DEXPECT=${expect}" -P ${fail})
  endforeach()
  # Out of memory: a clear message and exit code 1 (Linux's `ulimit -v`; not under the sanitizers,
  # which do not build the examples).
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    set(oom ${PROJECT_SOURCE_DIR}/tests/eval/check_out_of_memory.cmake)
    add_test(NAME prescient-eval.error.out_of_memory
             COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:prescient-eval> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/oom_eval
             "-DARGS=table1!--train!@DATA@!--test!@DATA@!--train-demos!1-2!--test-demos!3!--bases!100"
             "-DEXPECT=^prescient-eval: out of memory .*try fewer --bases" -P ${oom})
  endif()
  # --help and -h print the usage on stdout and exit 0, before any data is read.
  set(help ${PROJECT_SOURCE_DIR}/tests/eval/expect_help.cmake)
  foreach(tool prescient-eval icub_prescient predictor_loop promp_predict)
    add_test(NAME ${tool}.help COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:${tool}> -DARGS=--help "-DEXPECT=usage:.*--" -P ${help})
    add_test(NAME ${tool}.help_short COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:${tool}> -DARGS=-h "-DEXPECT=usage:.*--" -P ${help})
  endforeach()
  # prescient-eval: a bad command line gets the usage and exit code 2, and is found before any
  # data is read (here the training folder does not exist); bad data gets its message alone and
  # exit code 1.
  add_test(NAME eval.error.usage_on_bad_option
           COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:prescient-eval> "-DARGS=table1!--train!${tiny}/nope!--test!${tiny}!--bases!1"
           "-DEXPECT=--bases: expected an integer from 2 to 1000.*usage:" -DEXIT=2 "-DNOT_EXPECT=does not exist" -P ${fail})
  add_test(NAME eval.error.no_usage_on_bad_data
           COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:prescient-eval> "-DARGS=table1!--train!${tiny}/nope!--test!${tiny}"
           "-DEXPECT=does not exist" -DEXIT=1 "-DNOT_EXPECT=usage:" -P ${fail})
endif()

find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch2's main, compiled once.
add_library(prescient_catch_main OBJECT catch_main.cpp)
target_link_libraries(prescient_catch_main PUBLIC Catch2::Catch2)

# Unit tests (they generate their own data) and the tests on the recorded datasets in
# ../shared/data (those print PRESCIENT_SKIP and are reported as skipped when it is absent).
# The tree mirrors include/prescient/. Unity batches keep the Eigen-heavy build short.
add_executable(prescient_tests
  test_concepts.cpp
  promp/test_basis.cpp
  promp/test_learn.cpp
  promp/test_conditioning.cpp
  promp/test_phase_variability.cpp
  promp/test_amplitude_variability.cpp
  io/test_csv.cpp
  io/test_model_file.cpp
  io/test_task_set_file.cpp
  channel/test_delayed_channel.cpp
  channel/test_packet_queue.cpp
  anticipation/test_blender.cpp
  anticipation/test_continuation.cpp
  anticipation/test_jump_absorber.cpp
  anticipation/test_prediction_composer.cpp
  anticipation/test_soft_anticipation.cpp
  recognition/test_recognition.cpp
  recognition/test_motion_monitor.cpp
  timing/test_time_modulation.cpp
  pipeline/test_prescient_predictor.cpp
  pipeline/test_predictor_parts.cpp
  pipeline/test_sample_history.cpp
  pipeline/test_retimed_posterior.cpp
  pipeline/test_shared_models.cpp
  hqp/test_hierarchical_qp.cpp
  hqp/test_hqp_parts.cpp
  robot/test_icub_model.cpp
  control/test_whole_body_controller.cpp
  retarget/test_retargeting.cpp
  retarget/test_mvn_body.cpp
  data/test_recorded_data.cpp
  eval/test_eval_outputs.cpp)
set_target_properties(prescient_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
target_compile_definitions(prescient_tests PRIVATE PRESCIENT_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
find_package(Threads REQUIRED)  # the packet queue's tests run two threads
target_link_libraries(prescient_tests PRIVATE prescient::prescient prescient_dev_flags prescient_catch_main Catch2::Catch2
                                              Threads::Threads)
# prescient-eval's protocols (examples/eval) are headers too; their tests include them.
target_include_directories(prescient_tests PRIVATE ${PROJECT_SOURCE_DIR}/examples)
# A test whose name CTest splits (a ';' in it) or mangles runs a filter that matches nothing,
# which Catch2 v2 reports with exit code 0: "No tests ran" fails it instead.
set(PRESCIENT_NO_TEST_RAN "No tests ran|No test cases matched")
catch_discover_tests(prescient_tests PROPERTIES SKIP_REGULAR_EXPRESSION "PRESCIENT_SKIP"
                                                FAIL_REGULAR_EXPRESSION "${PRESCIENT_NO_TEST_RAN}")

# The no-allocation proof: its own executable so that every translation unit that includes Eigen
# sees the same configuration (EIGEN_RUNTIME_NO_MALLOC) and the allocation counter.
add_executable(prescient_realtime_tests realtime/test_no_allocation.cpp)
target_compile_definitions(prescient_realtime_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_link_libraries(prescient_realtime_tests PRIVATE prescient::prescient prescient_dev_flags prescient_catch_main Catch2::Catch2
                                                       Threads::Threads)
catch_discover_tests(prescient_realtime_tests PROPERTIES FAIL_REGULAR_EXPRESSION "${PRESCIENT_NO_TEST_RAN}")

# The tests on several threads (the packet queue, a task set shared by predictors) again under
# ThreadSanitizer, which sees a data race even where the run happens to give the right answer. Not in a build that already
# sanitizes (ASan and TSan do not combine), nor where the TSan runtime cannot start (some
# kernels' address-space layouts): configure then says so.
if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS -fsanitize=thread)
  set(CMAKE_REQUIRED_LINK_OPTIONS -fsanitize=thread)
  check_cxx_source_runs([=[
    #include <thread>
    int main() { int x = 0; std::thread t([&] { x = 1; }); t.join(); return x == 1 ? 0 : 1; }
  ]=] PRESCIENT_TSAN_RUNS)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(PRESCIENT_TSAN_RUNS)
    add_executable(prescient_tsan_tests catch_main.cpp channel/test_packet_queue.cpp pipeline/test_shared_models.cpp)
    target_compile_options(prescient_tsan_tests PRIVATE -fsanitize=thread -O1 -g)
    target_link_options(prescient_tsan_tests PRIVATE -fsanitize=thread)
    target_link_libraries(prescient_tsan_tests PRIVATE prescient::prescient prescient_dev_flags Catch2::Catch2 Threads::Threads)
    catch_discover_tests(prescient_tsan_tests TEST_PREFIX "tsan." PROPERTIES ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1"
                                                                     FAIL_REGULAR_EXPRESSION "${PRESCIENT_NO_TEST_RAN}")
  else()
    message(STATUS "prescient: ThreadSanitizer does not run here; the tests on several threads run without it")
  endif()
endif()

# A non-model passed where a concept is required must not compile.
add_executable(prescient_compile_fail_non_model EXCLUDE_FROM_ALL compile_fail/non_model_predictor.cpp)
target_link_libraries(prescient_compile_fail_non_model PRIVATE prescient::prescient)
add_test(NAME compile_fail.non_model_predictor
         COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target prescient_compile_fail_non_model)
set_tests_properties(compile_fail.non_model_predictor PROPERTIES
  PASS_REGULAR_EXPRESSION "constraints not satisfied|TrajectoryPredictor")

# The README's C++ snippets compile against the headers as they are (tests/readme/prelude.hpp
# declares what they take as given). Generated at configure time; README.md re-runs it. With
# the examples, as they are examples (the sanitizer build has neither).
if(PRESCIENT_BUILD_EXAMPLES)
  set(PRESCIENT_README ${PROJECT_SOURCE_DIR}/README.md)
  set(PRESCIENT_SNIPPETS ${CMAKE_CURRENT_BINARY_DIR}/readme_snippets.cpp)
  include(${CMAKE_CURRENT_SOURCE_DIR}/readme/snippets.cmake)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PRESCIENT_README})
  add_library(prescient_readme_snippets OBJECT EXCLUDE_FROM_ALL ${PRESCIENT_SNIPPETS})
  target_include_directories(prescient_readme_snippets PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/readme)
  target_link_libraries(prescient_readme_snippets PRIVATE prescient::prescient)
  target_compile_options(prescient_readme_snippets PRIVATE -O0)  # compiled, never run
  add_test(NAME readme.snippets COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target prescient_readme_snippets)
endif()

# Every public header compiles on its own (it includes what it uses): one translation unit per
# header, generated at configure time. With the examples, as the README's snippets (the
# sanitizer build has neither).
if(PRESCIENT_BUILD_EXAMPLES)
  file(GLOB_RECURSE prescient_headers CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/include
       ${PROJECT_SOURCE_DIR}/include/prescient/*.hpp)
  set(header_units)
  foreach(header ${prescient_headers})
    string(REGEX REPLACE "[/.]" "_" unit ${header})
    set(unit ${CMAKE_CURRENT_BINARY_DIR}/headers/${unit}.cpp)
    file(CONFIGURE OUTPUT ${unit} CONTENT "#include <${header}>\n")
    list(APPEND header_units ${unit})
  endforeach()
  add_library(prescient_header_check OBJECT EXCLUDE_FROM_ALL ${header_units})
  target_link_libraries(prescient_header_check PRIVATE prescient::prescient prescient_dev_flags)
  target_compile_options(prescient_header_check PRIVATE -O0)  # compiled, never run
  add_test(NAME headers.self_contained COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target prescient_header_check)
endif()

# The package is consumable by find_package (after install), add_subdirectory and FetchContent.
if(PRESCIENT_INSTALL)
  foreach(mode find_package add_subdirectory fetchcontent)
    add_test(NAME package.${mode}
             COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                     -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_${mode} -DCXX=${CMAKE_CXX_COMPILER}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
  endforeach()
endif()

find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch2's main, compiled once.
add_library(prescient_catch_main OBJECT catch_main.cpp)
target_link_libraries(prescient_catch_main PUBLIC Catch2::Catch2)

# Unit tests (they generate their own data). The tree mirrors include/prescient/.
add_executable(prescient_tests
  test_concepts.cpp
  promp/test_basis.cpp
  promp/test_learn.cpp
  promp/test_conditioning.cpp
  io/test_csv.cpp
  io/test_model_file.cpp)
target_link_libraries(prescient_tests PRIVATE prescient::prescient prescient_dev_flags prescient_catch_main Catch2::Catch2)
catch_discover_tests(prescient_tests)

# The no-allocation proof: its own executable so that every translation unit sees the same
# Eigen configuration (EIGEN_RUNTIME_NO_MALLOC) and the allocation counter.
add_executable(prescient_realtime_tests realtime/test_no_allocation.cpp catch_main.cpp)
target_compile_definitions(prescient_realtime_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_link_libraries(prescient_realtime_tests PRIVATE prescient::prescient prescient_dev_flags Catch2::Catch2)
catch_discover_tests(prescient_realtime_tests)

# Tests on the recorded datasets in ../shared/data: skipped (exit 77) when the data is absent.
add_executable(prescient_data_tests data/data_main.cpp data/test_recorded_data.cpp)
target_compile_definitions(prescient_data_tests PRIVATE
  PRESCIENT_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(prescient_data_tests PRIVATE prescient::prescient prescient_dev_flags Catch2::Catch2)
catch_discover_tests(prescient_data_tests PROPERTIES SKIP_RETURN_CODE 77)

# A non-model passed where a concept is required must not compile.
add_executable(prescient_compile_fail_non_model EXCLUDE_FROM_ALL compile_fail/non_model_predictor.cpp)
target_link_libraries(prescient_compile_fail_non_model PRIVATE prescient::prescient)
add_test(NAME compile_fail.non_model_predictor
         COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target prescient_compile_fail_non_model)
set_tests_properties(compile_fail.non_model_predictor PROPERTIES
  PASS_REGULAR_EXPRESSION "constraints not satisfied|TrajectoryPredictor")

# The package is consumable by find_package (after install), add_subdirectory and FetchContent.
if(PRESCIENT_INSTALL)
  add_test(NAME package.consumer
           COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -DCXX=${CMAKE_CXX_COMPILER}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
endif()

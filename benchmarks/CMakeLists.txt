# Benchmarks print figures; they are never timed tests.
add_executable(bench_promp bench_promp.cpp)
target_compile_definitions(bench_promp PRIVATE PRESCIENT_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(bench_promp PRIVATE prescient::prescient prescient_dev_flags)

add_executable(bench_predictor bench_predictor.cpp)
find_package(Threads REQUIRED)
target_link_libraries(bench_predictor PRIVATE prescient::prescient prescient_dev_flags Threads::Threads)

add_executable(bench_hqp bench_hqp.cpp)
target_link_libraries(bench_hqp PRIVATE prescient::prescient prescient_dev_flags)

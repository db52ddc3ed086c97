add_executable(promp_predict promp_predict.cpp)
target_compile_definitions(promp_predict PRIVATE PRESCIENT_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(promp_predict PRIVATE prescient::prescient prescient_dev_flags)

# The Table 1 / Table 2 evaluation tool.
add_executable(prescient-eval eval/prescient_eval.cpp)
target_link_libraries(prescient-eval PRIVATE prescient::prescient prescient_dev_flags)

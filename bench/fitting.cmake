add_executable(bench_fitting ${CMAKE_CURRENT_LIST_DIR}/bench_fitting.cc)
target_link_libraries(bench_fitting PRIVATE disc_fitting)

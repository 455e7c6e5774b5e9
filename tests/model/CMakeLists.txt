add_executable(model_tests
  thesis_table_test.cc
  formulation_test.cc
  integrator_test.cc
  params_test.cc
  batch_simulate_test.cc
)
target_link_libraries(model_tests PRIVATE disc_model GTest::gtest_main)
gtest_discover_tests(model_tests TEST_PREFIX "model." DISCOVERY_TIMEOUT 60 PROPERTIES LABELS fast)

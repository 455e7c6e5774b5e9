# Shooting fits of the aerodynamic coefficients (issue 3). Ceres stays private: no Ceres type in a
# public header of this module.
add_library(disc_fitting
  fit.cc
  landing.cc
  synthetic.cc
  testbed.cc
)
target_include_directories(disc_fitting PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_fitting PUBLIC disc_model disc_ballistic PRIVATE Ceres::ceres)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND NOT CMAKE_BUILD_TYPE STREQUAL "Debug")
  # The shooting residual integrates in ceres::Jet<double, 12>, whose arithmetic is Eigen
  # expressions on 12-vectors. With GCC's default growth limits the integrator's large functions
  # stop inlining them, and calls to 12-element loops took about 40 % of a joint fit's time
  # (perf). Measured with bench_fitting 1 2 (GCC 12, -O3): 50-track joint fit 3-D 4.94 -> 2.83 s,
  # 2-D 1.61 -> 0.87 s; compiling fit.cc 54 -> 72 s. Either limit alone gave nothing.
  set_source_files_properties(fit.cc PROPERTIES COMPILE_OPTIONS
    "--param=large-function-growth=2000;--param=inline-unit-growth=1000")
endif()

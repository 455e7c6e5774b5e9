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

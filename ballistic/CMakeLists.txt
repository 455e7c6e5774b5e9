# The one ballistic estimator (thesis §3.1): whole-track point-mass fit of k_D and k_M, and the
# conversion k -> C. Eigen and core only; used by tracking/ and fitting/.
add_library(disc_ballistic
  ballistic.cc
)
target_include_directories(disc_ballistic PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_ballistic PUBLIC disc_core Eigen3::Eigen)

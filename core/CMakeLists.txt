# core: errors, number formatting, atomic output, robust statistics. Standard library and Eigen
# only; every module may use it.
add_library(disc_core
  atomic_output.cc
  format.cc
  robust.cc
)
target_include_directories(disc_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_core PUBLIC Eigen3::Eigen)

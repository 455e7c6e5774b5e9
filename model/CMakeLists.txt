add_library(disc_model
  params.cc
  simulate.cc
  cvode_integrator.cc
)
target_include_directories(disc_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_model
  PUBLIC disc_core Eigen3::Eigen
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)

add_library(disc_model
  params.cc
  simulate.cc
  cvode_integrator.cc
  batch_simulate.cc
)
# Square roots in the lanes become vector instructions only without errno (never read here).
set_source_files_properties(batch_simulate.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)
target_include_directories(disc_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_model
  PUBLIC disc_core Eigen3::Eigen
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)

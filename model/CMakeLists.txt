add_library(disc_model
  params.cc
  simulate.cc
  cvode_integrator.cc
  batch_simulate.cc
)
# Square roots in the lanes become vector instructions only without errno (never read here).
# Contracting a * b + c to fused multiply-adds acts in the AVX2+FMA copy only (the generic
# x86-64 copy has no FMA instruction); GCC's default for C++, spelled out for other compilers.
set_source_files_properties(batch_simulate.cc PROPERTIES COMPILE_OPTIONS
                            "-fno-math-errno;-ffp-contract=fast")
if(DISC_FUZZ)
  # The fuzz targets (readers) never run the batched integrator, and clang's UBSan on its lanes
  # takes 9 minutes to compile this one file (measured; 69 s with ASan alone, 30 s without
  # either). Its UBSan run is the ci-sanitize build's (gcc), whose tests do run it.
  set_property(SOURCE batch_simulate.cc APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=undefined)
endif()
target_include_directories(disc_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_model
  PUBLIC disc_core Eigen3::Eigen
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)

# core: errors, number formatting, atomic output, robust statistics, ParallelFor, the build
# version. Standard library and Eigen only; every module may use it.
set(DISC_VERSION_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/disc_version_generated.h)
add_custom_target(disc_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${DISC_VERSION_HEADER}
          -DPROJECT_VERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${DISC_VERSION_HEADER}
  COMMENT "Version header (git describe)")

add_library(disc_core
  atomic_output.cc
  format.cc
  parallel.cc
  robust.cc
  stats.cc
  version.cc
)
add_dependencies(disc_core disc_version)
target_include_directories(disc_core PUBLIC ${PROJECT_SOURCE_DIR}
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(disc_core PUBLIC Eigen3::Eigen Threads::Threads)

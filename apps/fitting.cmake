# discfit (issue 3): app library with the testable RunDiscfit, the thin CLI main, and the
# generator of sample_tracks/.
add_library(disc_fit_app ${CMAKE_CURRENT_LIST_DIR}/discfit.cc)
target_link_libraries(disc_fit_app PUBLIC disc_fitting disc_app_common)
add_executable(discfit ${CMAKE_CURRENT_LIST_DIR}/discfit_main.cc)
# Ceres::ceres brings glog, which discfit quiets (Ceres logs before InitGoogleLogging otherwise).
target_link_libraries(discfit PRIVATE disc_fit_app CLI11::CLI11 Ceres::ceres)
add_executable(make_sample_tracks ${PROJECT_SOURCE_DIR}/sample_tracks/make_sample_tracks.cc)
target_link_libraries(make_sample_tracks PRIVATE disc_fitting disc_app_common)

# libFuzzer targets of the file and option readers (issue 13). Configured with -DDISC_FUZZ=ON
# and clang (scripts/fuzz.sh does both); every library is then built with the fuzzer's coverage
# instrumentation and address + undefined-behaviour sanitizers (top-level CMakeLists.txt).
set(_targets
  fuzz_track_csv:disc_app_common
  fuzz_tracker_export:disc_app_common
  fuzz_coefficients_json:disc_app_common
  fuzz_config_toml:disc_cli
  fuzz_grid:disc_sim_app)
foreach(entry ${_targets})
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 lib)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${lib})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()

# Shared CLI pieces: the track CSV format, the coefficient JSON, atomic output.
add_library(disc_app_common
  common/track_csv.cc
  common/coefficients_json.cc
  common/plot.cc
  fit_plots.cc
)
target_include_directories(disc_app_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_app_common PUBLIC disc_model nlohmann_json::nlohmann_json)

# The one CLI vocabulary of the three tools (apps/cli/vocabulary.h): shared options, --config,
# the exit-code policy. Every main links it.
add_library(disc_cli cli/vocabulary.cc)
target_include_directories(disc_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_cli PUBLIC disc_core CLI11::CLI11)

# discsim: the forward simulator.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/discsim_main.cc)
  add_library(disc_sim_app discsim.cc sweep.cc sim_plots.cc)
  target_link_libraries(disc_sim_app PUBLIC disc_app_common disc_model Threads::Threads)
  add_executable(discsim discsim_main.cc)
  target_link_libraries(discsim PRIVATE disc_sim_app disc_cli)
endif()

# Module apps owned by their issues: disctrack + render (tracking.cmake), discfit (fitting.cmake).
if(DISC_WITH_TRACKING)
  include(${CMAKE_CURRENT_SOURCE_DIR}/tracking.cmake OPTIONAL)
endif()
if(DISC_WITH_FITTING)
  include(${CMAKE_CURRENT_SOURCE_DIR}/fitting.cmake OPTIONAL)
endif()

# The mains (and render's subcommand) of the module apps use the vocabulary too.
foreach(t disctrack discfit disc_render_app)
  if(TARGET ${t})
    get_target_property(_type ${t} TYPE)
    if(_type STREQUAL "EXECUTABLE")
      target_link_libraries(${t} PRIVATE disc_cli)
    else()
      target_link_libraries(${t} PUBLIC disc_cli)
    endif()
  endif()
endforeach()

# discsim gets its render subcommand from the tracking module's app library.
if(TARGET discsim AND TARGET disc_render_app)
  target_link_libraries(discsim PRIVATE disc_render_app)
  target_compile_definitions(discsim PRIVATE DISC_HAVE_RENDER=1)
endif()

# The last step of scripts/demo.sh: true against recovered coefficients.
add_executable(demo_report demo_report.cc)
target_link_libraries(demo_report PRIVATE disc_app_common)

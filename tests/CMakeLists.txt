include(GoogleTest)
foreach(module core ballistic model apps tracking fitting)
  if(module STREQUAL "tracking" AND NOT DISC_WITH_TRACKING)
    continue()
  endif()
  if(module STREQUAL "fitting" AND NOT DISC_WITH_FITTING)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

# Layering: every #include follows the allowed arrows (cmake/check_layering.cmake); the fixture
# holds one violation of each kind, so the check is seen to fail.
add_test(NAME layering.includes
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)
add_test(NAME layering.fixture_violations_fail
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layering_fixture
                 -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)
set_tests_properties(layering.fixture_violations_fail PROPERTIES
  PASS_REGULAR_EXPRESSION "4 include\\(s\\) cross the allowed arrows")
set_tests_properties(layering.includes layering.fixture_violations_fail PROPERTIES LABELS fast)

# Formatting (STYLE.md: Google-based .clang-format, checked with clang-format 14).
find_program(CLANG_FORMAT_EXE NAMES clang-format-14 clang-format)
if(CLANG_FORMAT_EXE)
  file(GLOB_RECURSE DISC_FORMATTED_SOURCES CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/core/*.h ${PROJECT_SOURCE_DIR}/core/*.cc
       ${PROJECT_SOURCE_DIR}/ballistic/*.h ${PROJECT_SOURCE_DIR}/ballistic/*.cc
       ${PROJECT_SOURCE_DIR}/model/*.h ${PROJECT_SOURCE_DIR}/model/*.cc
       ${PROJECT_SOURCE_DIR}/tracking/*.h ${PROJECT_SOURCE_DIR}/tracking/*.cc
       ${PROJECT_SOURCE_DIR}/fitting/*.h ${PROJECT_SOURCE_DIR}/fitting/*.cc
       ${PROJECT_SOURCE_DIR}/apps/*.h ${PROJECT_SOURCE_DIR}/apps/*.cc
       ${PROJECT_SOURCE_DIR}/tests/*.h ${PROJECT_SOURCE_DIR}/tests/*.cc
       ${PROJECT_SOURCE_DIR}/bench/*.cc ${PROJECT_SOURCE_DIR}/sample_tracks/*.cc)
  add_test(NAME format.clang_format
           COMMAND ${CLANG_FORMAT_EXE} --dry-run --Werror ${DISC_FORMATTED_SOURCES})
endif()

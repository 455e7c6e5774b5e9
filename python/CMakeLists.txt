# The discflight Python module (issue 11): pybind11 over the app libraries. Built when Python 3
# (interpreter, development files, NumPy) and pybind11 are found; otherwise skipped with a
# message. The package is laid out in ${CMAKE_CURRENT_BINARY_DIR} (PYTHONPATH=build/release/python)
# and installed to ${DISC_PYTHON_INSTALL_DIR}.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  # Debian's Python, where python3-numpy and python3-pybind11 live; a pyenv python3 first on
  # PATH usually has neither.
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the discflight module")
endif()
if(DISC_SANITIZE)
  # An ASan-instrumented extension cannot be loaded by an uninstrumented python3.
  message(STATUS "discflight Python module: skipped with DISC_SANITIZE")
  return()
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(Python3_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "discflight Python module: skipped (needs Python 3 development files, NumPy and "
                 "pybind11: apt-get install python3-dev python3-numpy pybind11-dev)")
  return()
endif()
if(NOT TARGET disc_fit_app OR NOT TARGET disc_track_app OR NOT TARGET disc_sim_app)
  message(STATUS "discflight Python module: skipped (needs discsim, discfit and disctrack)")
  return()
endif()
message(STATUS "discflight Python module: ${Python3_EXECUTABLE} (${Python3_VERSION})")

pybind11_add_module(_discflight discflight.cc)
target_link_libraries(_discflight PRIVATE disc_sim_app disc_fit_app disc_track_app disc_cli)
set_target_properties(_discflight PROPERTIES LIBRARY_OUTPUT_DIRECTORY
                                             ${CMAKE_CURRENT_BINARY_DIR}/discflight)
configure_file(discflight/__init__.py ${CMAKE_CURRENT_BINARY_DIR}/discflight/__init__.py COPYONLY)

# cmake --install puts the package beside the tools: PREFIX/lib/python3/dist-packages (Debian's
# layout, on sys.path of /usr/bin/python3 for PREFIX=/usr and /usr/local; else set PYTHONPATH).
set(DISC_PYTHON_INSTALL_DIR "lib/python3/dist-packages"
    CACHE STRING "Install folder of the discflight Python package, relative to the prefix")
install(TARGETS _discflight LIBRARY DESTINATION ${DISC_PYTHON_INSTALL_DIR}/discflight)
install(FILES discflight/__init__.py DESTINATION ${DISC_PYTHON_INSTALL_DIR}/discflight)

set(DISC_PYTHON_MODULE_DIR ${CMAKE_CURRENT_BINARY_DIR} PARENT_SCOPE)
set(DISC_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)

# pytest suite (python/tests), run by ctest with the Python the module was built for. The CLIs
# it compares against come from this build.
if(DISC_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest"
                  RESULT_VARIABLE _no_pytest OUTPUT_QUIET ERROR_QUIET)
  if(_no_pytest)
    message(STATUS "discflight Python tests: skipped (no pytest for ${Python3_EXECUTABLE}: "
                   "apt-get install python3-pytest)")
  else()
    set(_env
        "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}"
        "DISCSIM=$<TARGET_FILE:discsim>"
        "DISCFIT=$<TARGET_FILE:discfit>"
        "DISCTRACK=$<TARGET_FILE:disctrack>"
        "DISC_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
        "MPLBACKEND=Agg")
    foreach(suite fly sweep fit per_track track errors interrupt example)
      add_test(NAME python.${suite}
               COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                       ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${suite}.py)
      set_tests_properties(python.${suite} PROPERTIES ENVIRONMENT "${_env}")
    endforeach()
    # python.fly runs the CLI 19 times (each start about 0.4 s: the OpenCV and FFmpeg libraries) and
    # python.interrupt waits for signals: not in the fast set.
    set_tests_properties(python.sweep python.errors PROPERTIES LABELS fast)
  endif()
endif()

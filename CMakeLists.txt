cmake_minimum_required(VERSION 3.25)
project(discflight VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DISC_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(DISC_BUILD_TESTS "Build the test suite" ON)
option(DISC_BUILD_BENCH "Build the benchmark programs" ON)
option(DISC_WITH_TRACKING "Build tracking/ and disctrack" ON)
option(DISC_WITH_FITTING "Build fitting/ and discfit" ON)
option(DISC_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(DISC_FUZZ "Build the libFuzzer targets in fuzz/ (clang; scripts/fuzz.sh)" OFF)

# The module libraries are linked into the Python extension (python/) too, a shared object.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow)
if(DISC_WERROR)
  # maybe-uninitialized stays a warning: GCC 12 reports it falsely through inlined Eigen
  # fixed-size vectors and std::string members at -O2 (seen in two test files; the values are
  # initialised), and which call sites it hits changes with unrelated edits.
  add_compile_options(-Werror -Wno-error=maybe-uninitialized)
endif()
if(DISC_SANITIZE)
  # Without UBSan's vptr, alignment and null checks: on the autodiff fit code (Eigen and Ceres
  # templates inlined many times over) they made one translation unit take 10 minutes to
  # compile (fitting/fit.cc: 579 s at -O2 -g, 52 s without them at -O1, measured). A null
  # dereference still stops under ASan (SEGV with a stack trace); x86 loads tolerate
  # misalignment, and the aligned SSE ones that do not fault.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr,alignment,null
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan (__SANITIZE_ADDRESS__) Eigen allocates with its own aligned malloc, which keeps the
  # original pointer in front of the block, while the prebuilt Ceres (libceres.a, no ASan) uses
  # plain malloc. Template functions such as MatrixXd::resize that are not inlined are shared
  # between the two at link time, so a matrix allocated by Ceres's copy and freed by ours read
  # 8 bytes in front of a malloc block (ASan heap-buffer-overflow in handmade_aligned_free, seen
  # in discfit's ballistic start). glibc's malloc and ASan's are 16-byte aligned on x86-64
  # (checked: 0 of 20,000 ASan blocks misaligned), Eigen's alignment here, so plain malloc
  # everywhere is right and the same as Ceres's.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

if(DISC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DISC_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED COMPONENTS cvode)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# The measured data shared with the project (../shared/data beside the checkout); read from
# there by tests, never copied into the repository. Tests that need it skip, saying so, when
# it cannot be found.
set(DISC_SHARED_DATA_DIR "" CACHE PATH "Folder holding ruellia_seed_track_2000fps.csv")
if(NOT DISC_SHARED_DATA_DIR)
  foreach(candidate "${PROJECT_SOURCE_DIR}/../shared/data" "/work/shared/data")
    if(EXISTS "${candidate}/ruellia_seed_track_2000fps.csv")
      get_filename_component(DISC_SHARED_DATA_DIR "${candidate}" ABSOLUTE)
      break()
    endif()
  endforeach()
endif()
if(DISC_SHARED_DATA_DIR)
  message(STATUS "Shared measured data: ${DISC_SHARED_DATA_DIR}")
else()
  message(WARNING "Shared measured data not found (../shared/data): real-data tests will skip")
endif()

# The version (with git describe) comes from core/version.h, generated at build time.

add_subdirectory(core)
add_subdirectory(ballistic)
add_subdirectory(model)
if(DISC_WITH_TRACKING)
  add_subdirectory(tracking)
endif()
if(DISC_WITH_FITTING)
  add_subdirectory(fitting)
endif()
add_subdirectory(apps)
if(DISC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DISC_FUZZ)
  add_subdirectory(fuzz)
endif()
if(DISC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
# The Python module (after tests: it registers its pytest suite with ctest).
add_subdirectory(python)

# cmake --install build/release --prefix ~/.local  puts the three tools in ~/.local/bin.
foreach(tool discsim disctrack discfit)
  if(TARGET ${tool})
    install(TARGETS ${tool} RUNTIME DESTINATION bin)
  endif()
endforeach()

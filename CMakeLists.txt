cmake_minimum_required(VERSION 3.22)
project(ptsim VERSION 0.1.0 LANGUAGES C CXX)

# ptsim: simulation engine for prescribed-time control (Polyakov & Krstic).
# One CMake target per engine module (engine/<module>/CMakeLists.txt); dependencies point one way:
#   math <- design <- {control, plant} <- simulation <- {scenario, io} <- sweep <- cli

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PTSIM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PTSIM_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(PTSIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PTSIM_BUILD_FUZZ "Build the libFuzzer targets (clang only; fuzz/README.md, tools/fuzz)" OFF)

# UBSan's alignment and null checks are left out: instrumenting every load and store with them
# was ~30 % of this build's compiler time (the math unity bundle at -g0 -O1: 44.9 s of CPU with
# them, 31.0 s without; the other suboptions one by one <= 2.3 s each; measured 2026-12-25), and
# the sanitizer build is the longest part of CI. What they would report is caught otherwise: a
# null dereference faults and ASan reports it with its stack (abort_on_error); a misaligned Eigen
# object fails Eigen's own alignment assertion (Debug keeps eigen_assert); x86-64 executes other
# misaligned scalar loads correctly (UB that these checks would name, but not a wrong result here).
if(PTSIM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=alignment,null
                      -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 CONFIG REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# MPI for `mpirun -np K ptsim sweep ...` (OpenMPI from Debian: libopenmpi-dev openmpi-bin).
# On by default when found; OFF builds the thread-parallel sweep only.
find_package(MPI QUIET COMPONENTS C)
option(PTSIM_WITH_MPI "Build ptsim sweep with MPI (mpirun -np K ptsim sweep ...)" ${MPI_C_FOUND})
if(PTSIM_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
endif()

# CSDP (Debian libsdp-dev) ships a library and headers but no CMake config.
find_path(CSDP_INCLUDE_DIR csdp/declarations.h REQUIRED)
find_library(CSDP_LIBRARY NAMES sdp REQUIRED)
find_package(LAPACK REQUIRED)
add_library(csdp::csdp UNKNOWN IMPORTED)
set_target_properties(csdp::csdp PROPERTIES
  IMPORTED_LOCATION "${CSDP_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${CSDP_INCLUDE_DIR}"
  INTERFACE_COMPILE_DEFINITIONS "NOSHORTS"
  INTERFACE_LINK_LIBRARIES "${LAPACK_LIBRARIES};m")

# Build metadata recorded in every output file: the git revision, regenerated at every build.
set(PTSIM_GENERATED_DIR ${PROJECT_BINARY_DIR}/generated)
add_custom_target(ptsim_git_revision ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${PTSIM_GENERATED_DIR}/ptsim_git_revision.hpp
          -P ${PROJECT_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${PTSIM_GENERATED_DIR}/ptsim_git_revision.hpp
  COMMENT "Recording the git revision")

function(ptsim_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
endfunction()

# Precompiled headers: Eigen and the standard headers (and, for the test programs, GoogleTest and
# GoogleMock) are parsed once per build instead of once per source file; a from-scratch build (CI,
# tools/setup) saves the parsing, about 1.3 s of CPU per file including Eigen and 1.6 s more per
# test file. Off by default under a compiler launcher (ccache): ccache caches files compiled with
# a precompiled header only with sloppiness=pch_defines,time_macros, and misses otherwise; with
# that setting, -DPTSIM_PRECOMPILED_HEADERS=ON works under ccache too. GCC checks that a
# precompiled header was made with the same options and macros as the file it serves, and
# ignores it otherwise (-Winvalid-pch warns), so a mismatch costs time, never correctness.
if(CMAKE_CXX_COMPILER_LAUNCHER)
  set(PTSIM_PCH_DEFAULT OFF)
else()
  set(PTSIM_PCH_DEFAULT ON)
endif()
option(PTSIM_PRECOMPILED_HEADERS "Precompile Eigen, GoogleTest and standard headers" ${PTSIM_PCH_DEFAULT})
set(PTSIM_PCH_HEADERS <algorithm> <cmath> <limits> <memory> <sstream> <stdexcept> <string>
    <vector> <Eigen/Dense> <unsupported/Eigen/MatrixFunctions>)

add_subdirectory(engine)

if(PTSIM_PRECOMPILED_HEADERS)
  # One precompiled header for the engine libraries (all compiled alike: -fPIC, no macro that the
  # headers read), made by ptsim_math, the first of them.
  target_precompile_headers(ptsim_math PRIVATE ${PTSIM_PCH_HEADERS})
  foreach(lib ptsim_design ptsim_plant ptsim_control ptsim_simulation ptsim_yaml_reader
              ptsim_scenario ptsim_io ptsim_hdf5 ptsim_sweep ptsim_cli_commands)
    target_precompile_headers(${lib} REUSE_FROM ptsim_math)
  endforeach()
endif()

if(PTSIM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(PTSIM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
add_subdirectory(fuzz)  # its replay test if PTSIM_BUILD_TESTS, its fuzzers if PTSIM_BUILD_FUZZ

# lbmlsm: partitioned LBM/LSM fluid-structure co-simulation (Buxton et al., PRE 71, 056707, 2005).
cmake_minimum_required(VERSION 3.22)
# C is needed by FindHDF5's compiler probing.
project(lbmlsm VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
option(LBMLSM_NATIVE "Compile with -march=native" ON)
option(LBMLSM_BUILD_TESTS "Build the GoogleTest suite" ON)
# Fuzz targets (fuzz/, clang's libFuzzer); everything is then built with ASan + UBSan and
# coverage instrumentation. Off by default, outside CI: see fuzz/run_fuzzers.sh.
option(LBMLSM_FUZZ "Build the libFuzzer targets in fuzz/ (clang only)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_compile_options(-Wall -Wextra -Wpedantic)
# GCC 12 reports false -Wmaybe-uninitialized inside Eigen's AVX-512 intrinsics with -march=native.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wno-maybe-uninitialized>)
endif()
if(LBMLSM_NATIVE AND CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-march=native)
endif()

if(LBMLSM_FUZZ)
  add_compile_options(-g -fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(cppzmq REQUIRED)
find_package(Protobuf REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# Python helpers use Debian's python3-numpy/-h5py/-matplotlib, which belong to /usr/bin/python3
# (a pyenv or venv python earlier on PATH would not see them).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)

add_subdirectory(proto)        # lbmlsm::coupling — protocol, scene, transport, HDF5/JSON helpers
add_subdirectory(solid_solver) # lbmlsm::solid + solid_solver executable
add_subdirectory(coupler)      # lbmlsm::analysis + coupler executable
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fluid_solver/CMakeLists.txt)
  add_subdirectory(fluid_solver)
endif()
add_subdirectory(bench)
if(LBMLSM_FUZZ)
  add_subdirectory(fuzz)
endif()

if(LBMLSM_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()

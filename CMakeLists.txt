cmake_minimum_required(VERSION 3.25)
project(cupd VERSION 0.1.0 DESCRIPTION "CUP acquisition, control and reconstruction daemon"
        LANGUAGES C CXX)   # C is needed by FindHDF5's try_compile (TOOLCHAIN.md §3)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(CUP_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(CUP_TSAN "Build with -fsanitize=thread (the daemon's threads; scripts/test's race pass)" OFF)
# The build machine is the machine that runs the daemon and CI (both build from source), so the
# kernels may use every instruction set it has.
option(CUP_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
option(CUP_BUILD_TESTS "Build the test suite" ON)
option(CUP_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(CUP_UNITY_TESTS "Compile each test executable's files in batches (unity build)" ON)

include(cmake/warnings.cmake)
include(cmake/dependencies.cmake)

if(CUP_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()
if(CUP_TSAN)
    if(CUP_SANITIZE)
        message(FATAL_ERROR "CUP_TSAN and CUP_SANITIZE cannot be combined: build them in two folders")
    endif()
    add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
    add_link_options(-fsanitize=thread)
endif()
if(CUP_NATIVE)
    add_compile_options(-march=native)
endif()

# Where the tests find ../shared (read in place, never copied into the tree).
set(CUP_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The project's shared/ folder")

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(daemon)
add_subdirectory(bench)
add_subdirectory(clients)

if(CUP_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()

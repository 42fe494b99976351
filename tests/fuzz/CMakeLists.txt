# The libFuzzer target for the socket's front door: LineFramer and the JSON-RPC request parser,
# then parameter validation and the response text, as the daemon's io thread runs them.
# A project of its own because -fsanitize=fuzzer needs clang (TOOLCHAIN.md §5) while the main
# build is g++; it compiles the few proto/ and core sources it needs itself, so nothing of the
# main build (OpenCV, Ceres, …) is pulled in. Configure with CMAKE_CXX_COMPILER=clang++-14;
# scripts/fuzz does that.
cmake_minimum_required(VERSION 3.25)
project(cup_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "tests/fuzz needs clang (-fsanitize=fuzzer); configure with "
                        "-DCMAKE_CXX_COMPILER=clang++-14, or run scripts/fuzz")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_package(nlohmann_json 3.11 REQUIRED)

get_filename_component(CUP_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
add_executable(proto_fuzzer
    proto_fuzzer.cpp
    ${CUP_ROOT}/proto/src/framing.cpp
    ${CUP_ROOT}/proto/src/jsonrpc.cpp
    ${CUP_ROOT}/proto/src/method_table.cpp
    ${CUP_ROOT}/core/src/error.cpp
)
target_include_directories(proto_fuzzer PRIVATE ${CUP_ROOT}/proto/include ${CUP_ROOT}/core/include)
target_link_libraries(proto_fuzzer PRIVATE nlohmann_json::nlohmann_json)
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
               -fno-omit-frame-pointer)
target_compile_options(proto_fuzzer PRIVATE ${fuzz_flags} -g -O1)
target_link_options(proto_fuzzer PRIVATE ${fuzz_flags})
# The g++ build is the warnings gate for proto/ and core/; clang's -Wconversion is wider
# (sign conversions), and a warning only clang sees should not fail the fuzz step of
# scripts/test. The harness itself is held to the house flags.
set_source_files_properties(proto_fuzzer.cpp PROPERTIES COMPILE_OPTIONS
    "-Wall;-Wextra;-Wpedantic;-Wshadow;-Wconversion;-Wnon-virtual-dtor;-Werror")

# One GoogleTest executable per folder. Labels: unit, sim, integration, bench-smoke; `slow`
# marks cases the sanitizer pass leaves out (scripts/test).
function(cup_add_test_executable name label)
    cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${ARG_SOURCES})
    # Test files share heavy headers (GoogleTest, nlohmann/json, spdlog) whose inline code each
    # file would generate again: compiled 8 to a batch, the tests build in half the time
    # (README, "Layout"). Each file keeps its helpers in `namespace CUP_TEST_FILE_SCOPE`
    # inside its anonymous namespace, unique per file in a batch and empty (a second anonymous
    # namespace) without batching, so that files sharing a batch cannot see each other's names.
    if(CUP_UNITY_TESTS)
        set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8
                              UNITY_BUILD_UNIQUE_ID CUP_TEST_FILE_SCOPE)
    else()
        target_compile_definitions(${name} PRIVATE CUP_TEST_FILE_SCOPE=)
    endif()
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
                          cup_test_support cup::warnings)
    gtest_discover_tests(${name}
        PROPERTIES LABELS ${label}
        DISCOVERY_TIMEOUT 60
        EXTRA_ARGS --gtest_color=no)
endfunction()

add_library(cup_test_support STATIC support/test_paths.cpp support/daemon_process.cpp)
target_include_directories(cup_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(cup_test_support PRIVATE
    CUP_SHARED_DIR="${CUP_SHARED_DIR}"
    CUP_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    CUP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(cup_test_support PUBLIC GTest::gtest nlohmann_json::nlohmann_json
                      PRIVATE cup::warnings)

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(daemon)
add_subdirectory(bench)
add_subdirectory(integration)
add_subdirectory(python)

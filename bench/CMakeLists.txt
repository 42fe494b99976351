# cup_bench_support: the SCI benchmark's .mat reader and what cup-bench shares with its tests.
# File I/O lives here, not in core.
add_library(cup_bench_support STATIC
    src/sci_dataset.cpp
)
add_library(cup::bench_support ALIAS cup_bench_support)
target_include_directories(cup_bench_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cup_bench_support PUBLIC cup::core PRIVATE PkgConfig::MATIO cup::warnings)

add_executable(cup-bench
    src/main.cpp
    src/sci_command.cpp
    src/cup_command.cpp
    src/lightspring_command.cpp
    src/lightspring_shot.cpp
    src/lightspring_matrix.cpp
    src/lightspring_matrix_command.cpp
    src/pulls.cpp
    src/pulls_command.cpp
    src/effects_matrix.cpp
    src/effects_command.cpp
)
target_link_libraries(cup-bench PRIVATE cup::bench_support cup::sim cup::core CLI11::CLI11
                      nlohmann_json::nlohmann_json cup::warnings)

if(CUP_BUILD_BENCH)
    add_executable(cup-kernels-bench src/kernels_bench.cpp src/tv_bench.cpp)
    target_link_libraries(cup-kernels-bench PRIVATE cup::core benchmark::benchmark cup::warnings)
    # The store's save and load against a plain write + fsync of the same bytes (the figure
    # ShotStore's tests used to assert with a timer).
    add_executable(cup-store-bench src/store_bench.cpp ${CMAKE_SOURCE_DIR}/tests/daemon/shot_fixtures.cpp)
    target_include_directories(cup-store-bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/daemon)
    target_link_libraries(cup-store-bench PRIVATE cup::daemon benchmark::benchmark cup::warnings)
endif()

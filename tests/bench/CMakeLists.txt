cup_add_test_executable(bench_tests bench-smoke
    SOURCES
        sci_dataset_test.cpp
        cli_test.cpp
        cupctl_theory_test.cpp
        cup_command_test.cpp
        lightspring_matrix_test.cpp
        effects_test.cpp
    LIBS cup::bench_support cup::core PkgConfig::MATIO nlohmann_json::nlohmann_json)
add_dependencies(bench_tests cup-bench cupctl)

# cupctl's daemon commands against an in-test fake cupd (fake_cupd.h), its parts, and the RPC
# client under the fake playing a broken server; apart from bench_tests so that they need
# neither cup-bench nor the SCI data.
cup_add_test_executable(cupctl_tests unit
    SOURCES
        cupctl_daemon_test.cpp
        cupctl_parts_test.cpp
        rpc_client_test.cpp
        fake_cupd.cpp
    LIBS cup::cupctl nlohmann_json::nlohmann_json)
add_dependencies(cupctl_tests cupctl)

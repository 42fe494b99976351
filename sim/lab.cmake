# SimLab: the world wired to the simulated devices (sim/include/cup/sim/lab.h).
target_sources(cup_sim PRIVATE
    src/world_config_json.cpp
    src/lab.cpp
    src/lab_config.cpp
    src/lab_devices.cpp
    src/lab_faults.cpp
    src/lab_ports.cpp
    src/lab_render.cpp
    src/lab_truth.cpp
)
target_link_libraries(cup_sim PUBLIC nlohmann_json::nlohmann_json)

# cupd-sim: the whole simulated lab as its own process, endpoints from a daemon config.
add_executable(cupd-sim
    tools/cupd_sim_main.cpp
    tools/cupd_sim_config.cpp
)
target_include_directories(cupd-sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(cupd-sim PRIVATE cup::sim CLI11::CLI11 spdlog::spdlog Threads::Threads
                      cup::warnings)

# The simulated delay stage: a libmodbus TCP server with motion dynamics and fault knobs.
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
target_sources(cup_sim PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/src/protocol/stage_manual.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/stage_motion.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/stage_faults.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/stage_controller.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/stage_simulator.cpp
)
# The register map and its encoding are the simulator's own (protocol/stage_manual.h, from
# DEVICES.md), not the driver's: the driver's tests against it compare the two.
target_link_libraries(cup_sim PUBLIC cup::drivers
                      PRIVATE PkgConfig::MODBUS spdlog::spdlog Threads::Threads)

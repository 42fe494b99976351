# protocol_manual_test speaks to the simulated stage with libmodbus itself.
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
cup_add_test_executable(sim_tests sim
    SOURCES
        protocol_manual_test.cpp
        world_test.cpp
        world_sweep_test.cpp
        world_sweep_errors_test.cpp
        world_noise_test.cpp
        world_optics_test.cpp
        world_dmd_affine_test.cpp
        world_source_test.cpp
        world_config_test.cpp
        world_effects_test.cpp
        lab_config_test.cpp
    LIBS cup::sim cup::core PkgConfig::MODBUS)

# SimLab and cupd-sim through the real drivers. Each case runs as its own process in its own
# network namespace with 127.0.0.8 on its lo (tests/support/netns_run.sh, as the camera tests
# do): the simulated camera's GVCP port is fixed, and cupd-sim binds the lab's fixed ports.
set(_cupSavedEmulator "${CMAKE_CROSSCOMPILING_EMULATOR}")
set(CMAKE_CROSSCOMPILING_EMULATOR /bin/sh "${CMAKE_SOURCE_DIR}/tests/support/netns_run.sh" 127.0.0.8)
cup_add_test_executable(lab_tests sim
    SOURCES
        lab_wiring_test.cpp
        lab_fault_test.cpp
        lab_shot_test.cpp
        lab_process_test.cpp
        sim_process.cpp
    LIBS cup::sim cup::drivers cup::core)
set(CMAKE_CROSSCOMPILING_EMULATOR "${_cupSavedEmulator}")
unset(_cupSavedEmulator)
add_dependencies(lab_tests cupd-sim)  # the process tests run the one built beside them

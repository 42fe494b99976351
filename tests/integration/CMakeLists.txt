# The whole daemon over real sockets on loopback: each test starts its own cupd on a free port.
# cupd's default config runs the simulated lab in-process, whose GigE Vision camera needs GVCP
# port 3956 on 127.0.0.1 to itself: every test case runs in its own network namespace
# (tests/support/netns_run.sh, as the camera tests do), so cases run side by side.
set(_cupSavedEmulator "${CMAKE_CROSSCOMPILING_EMULATOR}")
set(CMAKE_CROSSCOMPILING_EMULATOR /bin/sh "${CMAKE_SOURCE_DIR}/tests/support/netns_run.sh" 127.0.0.7)
cup_add_test_executable(integration_tests integration
    SOURCES
        protocol_test.cpp
        access_test.cpp
        devices_test.cpp
        shot_test.cpp
        sweep_test.cpp
        pictures_test.cpp
        calibration_gain_test.cpp
        calibration_mask_affine_test.cpp
        calibration_sweep_test.cpp
        limits_test.cpp
        hardening_test.cpp
        responsiveness_test.cpp
    LIBS cup::client cup::core cup::drivers nlohmann_json::nlohmann_json HDF5::HDF5
         opencv_imgcodecs opencv_core)
set(CMAKE_CROSSCOMPILING_EMULATOR "${_cupSavedEmulator}")
unset(_cupSavedEmulator)
add_dependencies(integration_tests cupd)

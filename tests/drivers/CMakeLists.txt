# Wire-level tests of each real driver against its simulated device (loopback only).
include(stage.cmake)
include(dmd.cmake)
include(camera.cmake)
include(streak.cmake)

# The `devices` block parser (no device needed).
cup_add_test_executable(device_config_tests unit
    SOURCES device_config_test.cpp
    LIBS cup::drivers)

# cup_drivers: one interface per instrument and its real backends.
add_library(cup_drivers STATIC
    src/device.cpp
)
add_library(cup::drivers ALIAS cup_drivers)
target_include_directories(cup_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cup_drivers PUBLIC cup::core Threads::Threads
                      PRIVATE spdlog::spdlog cup::warnings)

# Each instrument's sources and dependencies, one fragment per instrument.
include(stage.cmake)
include(dmd.cmake)
include(camera.cmake)
include(streak.cmake)

# The `devices` block of a daemon config → the drivers above (strict JSON, keys named in errors).
target_sources(cup_drivers PRIVATE
    src/device_config.cpp
    src/device_config_fields.cpp
    src/device_config_make.cpp
    src/device_config_stage.cpp
)
target_link_libraries(cup_drivers PUBLIC nlohmann_json::nlohmann_json)

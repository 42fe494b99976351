# cup_sim: the simulated lab — one physical world (written independently of core's operator)
# and the devices that speak the real protocols.
add_library(cup_sim STATIC
    src/world_config.cpp
    src/streak_settings.cpp
    src/random_stream.cpp
    src/source_model.cpp
    src/mask_optics.cpp
    src/mask_affine_optics.cpp
    src/sweep_renderer.cpp
    src/sensor_blur.cpp
    src/sensor_noise.cpp
    src/gain_map.cpp
    src/stray_light.cpp
    src/world.cpp
)
add_library(cup::sim ALIAS cup_sim)
target_include_directories(cup_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                   PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(cup_sim PUBLIC cup::core cup::drivers PRIVATE cup::warnings)

# The simulated devices, one fragment per instrument.
include(stage.cmake)
include(dmd.cmake)
include(camera.cmake)
include(streak.cmake)
# The simulated lab as one piece (SimLab), and cupd-sim, which runs it as its own process.
include(lab.cmake)

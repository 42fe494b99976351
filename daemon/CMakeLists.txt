# cup_daemon: the server, sessions and roles, event bus, jobs, shots, storage, config; and cupd.
file(READ ${CMAKE_SOURCE_DIR}/config/sim.json CUP_SIM_CONFIG_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/config/sim.json)
configure_file(embedded_config.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_config.h @ONLY)

add_library(cup_daemon STATIC
    src/access.cpp
    src/app.cpp
    src/config.cpp
    src/dispatcher.cpp
    src/event_bus.cpp
    src/server.cpp
    src/system_methods.cpp
    src/jobs/coalesced_reads.cpp
    src/jobs/job_runner.cpp
    src/jobs/read_pool.cpp
    src/lab/device_json.cpp
    src/lab/lab.cpp
    src/lab/source_state.cpp
    src/methods/device_methods.cpp
    src/methods/instrument_methods.cpp
    src/methods/shot_methods.cpp
    src/methods/sim_methods.cpp
    src/methods/sweep_methods.cpp
    src/net/accept_backoff.cpp
    src/net/unix_listener.cpp
    src/shot/acquisition.cpp
    src/shot/calibration_store.cpp
    src/shot/shot_pipeline.cpp
    src/shot/shot_result.cpp
    src/sweep/sweep_manager.cpp
    src/sweep/sweep_plan.cpp
    src/sweep/sweep_record.cpp
    src/sweep/sweep_state.cpp
)
add_library(cup::daemon ALIAS cup_daemon)
target_include_directories(cup_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                      PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(cup_daemon PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED)
target_link_libraries(cup_daemon PUBLIC cup::proto cup::core cup::drivers Threads::Threads
                      PRIVATE cup::sim spdlog::spdlog opencv_core opencv_imgcodecs cup::warnings)
# HDF5 shot files and the npy/png encodings (daemon/src/storage/).
include(${CMAKE_CURRENT_SOURCE_DIR}/storage.cmake OPTIONAL)
# The operator's pictures (daemon/src/pictures/).
include(${CMAKE_CURRENT_SOURCE_DIR}/pictures.cmake)

add_executable(cupd src/main.cpp)
target_link_libraries(cupd PRIVATE cup::daemon CLI11::CLI11 spdlog::spdlog cup::warnings)

# The emulated DLPC900: its own transcription of TI's protocol, controller, its own ERLE
# decoder, the in-process transport and the hid-tcp server.
target_sources(cup_sim PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/src/protocol/dlpc900_manual.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/dlpc900_command_assembler.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/dlpc900_controller.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/dlpc900_emulator.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/dlpc900_erle_decoder.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/dlpc900_faults.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/dmd_emulator_transport.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/dmd_hid_tcp_server.cpp
)
target_link_libraries(cup_sim PRIVATE spdlog::spdlog)

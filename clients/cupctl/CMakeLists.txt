# cupctl's commands live in a library so that the tests can hold its pieces (progress display,
# summary formatting, base64) to their contract without going through a process.
add_library(cup_cupctl STATIC
    command_line.cpp
    session.cpp
    output.cpp
    base64.cpp
    progress.cpp
    shot_summary.cpp
    theory_command.cpp
    daemon_commands.cpp
    shot_commands.cpp
    instrument_commands.cpp
    sweep_commands.cpp
)
add_library(cup::cupctl ALIAS cup_cupctl)
target_include_directories(cup_cupctl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cup_cupctl PUBLIC cup::client cup::core CLI11::CLI11
                      nlohmann_json::nlohmann_json PRIVATE cup::warnings)

add_executable(cupctl main.cpp)
target_link_libraries(cupctl PRIVATE cup::cupctl cup::warnings)

# The simulated streak unit: a RemoteEx server on loopback whose settings the world reads.
target_sources(cup_sim PRIVATE
    src/protocol/remoteex_manual.cpp
    src/streak_unit_model.cpp
    src/streak_unit_server.cpp
)
target_link_libraries(cup_sim PUBLIC cup::drivers PRIVATE spdlog::spdlog)

# cup_client: the blocking JSON-RPC client cupctl and the integration tests use. Its lines are
# cut by proto's LineFramer, the daemon's own framing (proto needs nothing beyond core).
add_library(cup_client STATIC src/rpc_client.cpp)
add_library(cup::client ALIAS cup_client)
target_include_directories(cup_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cup_client PUBLIC cup::proto cup::core nlohmann_json::nlohmann_json PRIVATE cup::warnings)

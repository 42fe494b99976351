#pragma once
// A blocking JSON-RPC client for cupd over TCP or a Unix socket, with a deadline on every call:
// what cupctl and the integration tests use. Events that arrive while waiting for a response
// are kept in order for nextEvent(). Thread-bound: one thread per client.

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

namespace cup::client {

using Json = nlohmann::json;
using Milliseconds = std::chrono::milliseconds;
// Called with each `event` notification as it arrives during a call.
using EventHandler = std::function<void(const Json& event)>;

class RpcClient {
public:
    RpcClient() = default;
    ~RpcClient();
    RpcClient(RpcClient&& other) noexcept;
    RpcClient& operator=(RpcClient&& other) noexcept;
    RpcClient(const RpcClient&) = delete;
    RpcClient& operator=(const RpcClient&) = delete;

    // `bindAddress` (optional) is the local address to connect from, e.g. 127.0.0.9 to appear
    // as an untrusted peer in tests.
    static Expected<RpcClient> connectTcp(const std::string& host, std::uint16_t port,
                                          Milliseconds timeout = Milliseconds(5000),
                                          const std::string& bindAddress = {});
    static Expected<RpcClient> connectUnix(const std::string& path,
                                           Milliseconds timeout = Milliseconds(5000));

    // Sends a request and waits for its response. A JSON-RPC error response becomes an Error
    // with its code, message and data; no answer within `timeout` is kTimeout.
    Expected<Json> call(const std::string& method, Json params = Json::object(),
                        Milliseconds timeout = Milliseconds(30000));
    // The same, handing the events that arrive meanwhile to `onEvent` as they come (e.g. a
    // shot's progress while shot.acquire waits) instead of keeping them for nextEvent().
    Expected<Json> call(const std::string& method, Json params, Milliseconds timeout,
                        const EventHandler& onEvent);
    // Raw exchange for protocol tests: sends `line` (a newline is added) and returns the next
    // line that is not an event notification.
    Expected<std::string> exchangeRaw(const std::string& line, Milliseconds timeout);
    Status sendRaw(const std::string& bytes);
    Expected<std::string> readLine(Milliseconds timeout);
    // The next server notification (`event`), waiting up to `timeout`.
    Expected<Json> nextEvent(Milliseconds timeout);
    bool connected() const { return fd_ >= 0; }
    void close();

private:
    explicit RpcClient(int fd) : fd_(fd) {}
    Expected<std::string> readRawLine(std::chrono::steady_clock::time_point deadline);

    int fd_ = -1;
    std::int64_t nextId_ = 1;
    std::string buffer_;
    std::deque<Json> events_;
};

// Error from a JSON-RPC error object.
Error errorFromJson(const Json& error);

// The client's own failures reuse the API's codes (kDeviceUnavailable: no connection or it was
// lost; kTimeout: no answer in time) and say so in data["transport"], so that a caller can tell
// "cupd is unreachable" from "cupd says the device is unavailable".
bool isTransportError(const Error& error);

}  // namespace cup::client

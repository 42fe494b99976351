#pragma once
// A blocking JSON-RPC client for cupd over TCP or a Unix socket, with a deadline on every call:
// what cupctl and the integration tests use. Events that arrive while waiting for a response
// are kept in order for nextEvent(). Thread-bound: one thread per client.
//
// It survives a broken server: lines are cut by proto's LineFramer under a limit (a longer
// one ends the connection with an error, it is never buffered whole), each byte is scanned for
// '\n' once however the line arrives, and a message nested deeper than kMaxNesting is never
// built as a value (its reply is an error; as an event it is skipped), so that neither the
// parse nor a later copy or dump of the value can recurse past the stack. A line that is not
// JSON is skipped and counted (unreadableLines()); a call that then gets no answer says so.

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>
#include <cup/proto/framing.h>

namespace cup::client {

using Json = nlohmann::json;
using Milliseconds = std::chrono::milliseconds;
// Called with each `event` notification as it arrives during a call.
using EventHandler = std::function<void(const Json& event)>;

// The longest line the client takes from cupd. Replies can be large: shot.data of a 32-frame
// 256x256 cube is 8 MiB of float32, an 11.2 MB line of base64; the limit leaves room for cubes
// 20 times that and is the Python client's (transport.py, DEFAULT_REPLY_LIMIT).
inline constexpr std::size_t kDefaultLineLimit = std::size_t{256} << 20;
// The deepest nesting of arrays and objects the client builds a value from: far above what
// cupd sends (its deepest reply, rpc.discover's, nests 8 levels; a shot summary 6).
inline constexpr std::size_t kMaxNesting = 64;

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
    // `lineLimit` bounds each line received (kDefaultLineLimit).
    static Expected<RpcClient> connectTcp(const std::string& host, std::uint16_t port,
                                          Milliseconds timeout = Milliseconds(5000),
                                          const std::string& bindAddress = {},
                                          std::size_t lineLimit = kDefaultLineLimit);
    static Expected<RpcClient> connectUnix(const std::string& path,
                                           Milliseconds timeout = Milliseconds(5000),
                                           std::size_t lineLimit = kDefaultLineLimit);

    // Sends a request and waits for its response. A JSON-RPC error response becomes an Error
    // with its code, message and data; no answer within `timeout` is kTimeout. A line over the
    // limit closes the connection (kDeviceUnavailable); a reply nested deeper than kMaxNesting
    // is kInternal; both say data["transport"] = "protocol".
    Expected<Json> call(const std::string& method, Json params = Json::object(),
                        Milliseconds timeout = Milliseconds(30000));
    // The same, handing the events that arrive meanwhile to `onEvent` as they come (e.g. a
    // shot's progress while shot.acquire waits) instead of keeping them for nextEvent().
    Expected<Json> call(const std::string& method, Json params, Milliseconds timeout,
                        const EventHandler& onEvent);
    // Raw exchange for protocol tests: sends `line` (a newline is added) and returns the next
    // line that is not an event notification. readLine() returns each line as it came (without
    // its '\n' and a trailing '\r'), under the same line limit.
    Expected<std::string> exchangeRaw(const std::string& line, Milliseconds timeout);
    Status sendRaw(const std::string& bytes);
    Expected<std::string> readLine(Milliseconds timeout);
    // The next server notification (`event`), waiting up to `timeout`.
    Expected<Json> nextEvent(Milliseconds timeout);
    bool connected() const { return fd_ >= 0; }
    void close();
    std::size_t lineLimit() const { return framer_.limit(); }
    // Lines skipped so far because they were not JSON, not an object, or nested too deeply
    // (an event or a stray reply); the last one's reason.
    std::size_t unreadableLines() const { return unreadable_; }
    const std::string& lastUnreadable() const { return lastUnreadable_; }

private:
    RpcClient(int fd, std::size_t lineLimit) : fd_(fd), framer_(lineLimit) {}
    Expected<std::string> readRawLine(std::chrono::steady_clock::time_point deadline);
    void skipUnreadable(std::string why);

    int fd_ = -1;
    std::int64_t nextId_ = 1;
    proto::LineFramer framer_{kDefaultLineLimit};
    std::deque<Json> events_;
    std::size_t unreadable_ = 0;
    std::string lastUnreadable_;
};

// Error from a JSON-RPC error object.
Error errorFromJson(const Json& error);

// The client's own failures reuse the API's codes (kDeviceUnavailable: no connection or it was
// lost; kTimeout: no answer in time) and say so in data["transport"] ("connect", "lost",
// "timeout", or "protocol": cupd sent what the client does not read), so that a caller can tell
// "cupd is unreachable" from "cupd says the device is unavailable".
bool isTransportError(const Error& error);

}  // namespace cup::client

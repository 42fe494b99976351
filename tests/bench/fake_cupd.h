#pragma once
// A stand-in for cupd in cupctl's tests: newline-delimited JSON-RPC on 127.0.0.1 (a free port),
// answering each method with a canned result or error (API.md's shapes), optionally sending
// `event` notifications before or after the answer, or bytes of its own (a broken server's
// lines: too long, too deep, not UTF-8), and recording every request it got. It
// serves one connection at a time on its own thread, and stops by itself when destroyed or
// after a minute without traffic, so that a test that goes wrong cannot hang.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace cup::test {

class FakeCupd {
public:
    using Json = nlohmann::json;

    struct Reply {
        Json result = Json::object();
        std::optional<Json> error;       // a JSON-RPC error object instead of the result
        std::vector<Json> eventsBefore;  // `event` notifications sent before the answer
        std::vector<Json> eventsAfter;   // … and after it
        bool answer = true;              // false: never answer (the client's timeout)
        bool closeAfter = false;         // close the connection after this request
        // Bytes sent as they are (no newline added) after eventsBefore: lines a broken server
        // might send, or one without an end.
        std::vector<std::string> rawBefore;
        // Sent as it is instead of the answer when not empty, its first "$ID" replaced by the
        // request's id: a reply that the JSON library here could not even build.
        std::string rawAnswer;
    };
    using Handler = std::function<Reply(const Json& params)>;

    FakeCupd();
    ~FakeCupd();
    FakeCupd(const FakeCupd&) = delete;
    FakeCupd& operator=(const FakeCupd&) = delete;

    std::uint16_t port() const { return port_; }
    std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

    // Methods without a handler get −32601 as a real cupd would answer.
    void on(const std::string& method, Handler handler);
    void onResult(const std::string& method, Json result);
    void onError(const std::string& method, int code, const std::string& message,
                 Json data = Json::object());

    // Every request received so far, in order ({method, params, id}).
    std::vector<Json> requests() const;
    // The params of the last request for `method`, or null when none came.
    Json lastParams(const std::string& method) const;

    // An `event` notification as cupd sends it.
    static Json event(const std::string& topic, std::int64_t seq, Json data);
    static Json error(int code, const std::string& message, Json data = Json::object());

private:
    void serve();
    void serveConnection(int fd);
    bool send(int fd, const Json& message);
    static bool sendBytes(int fd, const std::string& bytes);

    int listenFd_ = -1;
    std::uint16_t port_ = 0;
    std::atomic<bool> stop_{false};
    mutable std::mutex mutex_;
    std::map<std::string, Handler> handlers_;
    std::vector<Json> requests_;
    std::thread thread_;
};

}  // namespace cup::test

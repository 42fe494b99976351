#include <cup/client/rpc_client.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string_view>

namespace cup::client {

namespace {

using Clock = std::chrono::steady_clock;

Error connectError(const std::string& where, const std::string& why) {
    Error e{ErrorCode::kDeviceUnavailable,
            "cannot connect to cupd at " + where + ": " + why +
                " (is cupd running? start it with ./scripts/run)",
            {}};
    e.data["address"] = where;
    e.data["transport"] = std::string("connect");
    return e;
}

Error transportError(ErrorCode code, std::string message, const char* what) {
    Error e{code, std::move(message), {}};
    e.data["transport"] = std::string(what);
    return e;
}

bool isEvent(const Json& j) {
    return j.is_object() && j.contains("method") && j["method"] == "event";
}

// Whether `text` opens more than `limit` arrays or objects inside each other (brackets within
// strings do not count). One pass, no recursion; stops at the first level past the limit.
bool nestsDeeperThan(std::string_view text, std::size_t limit) {
    std::size_t depth = 0;
    for (std::size_t k = 0; k < text.size(); ++k) {
        switch (text[k]) {
            case '"':
                // Skip the string: to the next quote that no backslash escapes.
                for (++k; k < text.size() && text[k] != '"'; ++k) {
                    if (text[k] == '\\') ++k;
                }
                break;
            case '[':
            case '{':
                if (++depth > limit) return true;
                break;
            case ']':
            case '}':
                if (depth > 0) --depth;
                break;
            default:
                break;
        }
    }
    return false;
}

// One line from cupd, parsed without ever building a value nested deeper than kMaxNesting.
struct Message {
    Json value;            // discarded when the line is not JSON
    bool tooDeep = false;  // value holds only its outer levels
};

Message parseMessage(const std::string& line) {
    if (!nestsDeeperThan(line, kMaxNesting)) return {Json::parse(line, nullptr, false), false};
    // Only the outer levels, to tell a reply (and whose) from an event: nlohmann's parser keeps
    // its own stack on the heap, and the callback drops each container past the limit as it
    // opens, so that the value built stays shallow.
    const Json::parser_callback_t shallow = [](int depth, Json::parse_event_t event, Json&) {
        const bool opens =
            event == Json::parse_event_t::object_start || event == Json::parse_event_t::array_start;
        return !(opens && depth >= static_cast<int>(kMaxNesting));
    };
    return {Json::parse(line, shallow, false), true};
}

std::string tooDeepMessage() {
    return "nested deeper than " + std::to_string(kMaxNesting) + " levels";
}

int remainingMs(Clock::time_point deadline) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    return left > 0 ? static_cast<int>(std::min<long long>(left, 1 << 30)) : 0;
}

// Non-blocking connect bounded by the deadline.
Status connectWithin(int fd, const sockaddr* address, socklen_t length,
                     Clock::time_point deadline, const std::string& where) {
    const int flags = fcntl(fd, F_GETFL, 0);
    fcntl(fd, F_SETFL, flags | O_NONBLOCK);
    if (::connect(fd, address, length) != 0) {
        if (errno != EINPROGRESS) return connectError(where, std::strerror(errno));
        pollfd p{fd, POLLOUT, 0};
        if (::poll(&p, 1, remainingMs(deadline)) <= 0) return connectError(where, "timed out");
        int err = 0;
        socklen_t len = sizeof err;
        getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
        if (err != 0) return connectError(where, std::strerror(err));
    }
    fcntl(fd, F_SETFL, flags);
    return ok();
}

}  // namespace

Error errorFromJson(const Json& error) {
    // Read defensively: a malformed error object from a peer must not throw in the client.
    Error e;
    const Json code = error.is_object() ? error.value("code", Json()) : Json();
    e.code = code.is_number_integer() ? static_cast<ErrorCode>(code.get<int>())
                                      : ErrorCode::kInternal;
    const Json message = error.is_object() ? error.value("message", Json()) : Json();
    e.message = message.is_string() ? message.get<std::string>()
                                    : std::string("error without a message");
    if (error.is_object() && error.contains("data") && error["data"].is_object()) {
        for (const auto& [key, value] : error["data"].items()) {
            if (key == "transport") continue;  // reserved for the client's own failures
            if (value.is_string()) e.data[key] = value.get<std::string>();
            else if (value.is_boolean()) e.data[key] = value.get<bool>();
            else if (value.is_number_integer()) e.data[key] = value.get<std::int64_t>();
            else if (value.is_number()) e.data[key] = value.get<double>();
            else e.data[key] = value.dump();
        }
    }
    return e;
}

RpcClient::~RpcClient() { close(); }

RpcClient::RpcClient(RpcClient&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      nextId_(other.nextId_),
      framer_(std::move(other.framer_)),
      events_(std::move(other.events_)),
      unreadable_(other.unreadable_),
      lastUnreadable_(std::move(other.lastUnreadable_)) {}

RpcClient& RpcClient::operator=(RpcClient&& other) noexcept {
    if (this != &other) {
        close();
        fd_ = std::exchange(other.fd_, -1);
        nextId_ = other.nextId_;
        framer_ = std::move(other.framer_);
        events_ = std::move(other.events_);
        unreadable_ = other.unreadable_;
        lastUnreadable_ = std::move(other.lastUnreadable_);
    }
    return *this;
}

void RpcClient::close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

Expected<RpcClient> RpcClient::connectTcp(const std::string& host, std::uint16_t port,
                                          Milliseconds timeout, const std::string& bindAddress,
                                          std::size_t lineLimit) {
    const std::string where = host + ":" + std::to_string(port);
    const auto deadline = Clock::now() + timeout;
    addrinfo hints{};
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found) != 0 || !found) {
        return connectError(where, "unknown host");
    }
    const int fd = ::socket(found->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        freeaddrinfo(found);
        return connectError(where, std::strerror(errno));
    }
    RpcClient client(fd, lineLimit);
    if (!bindAddress.empty()) {
        sockaddr_in local{};
        local.sin_family = AF_INET;
        if (inet_pton(AF_INET, bindAddress.c_str(), &local.sin_addr) != 1 ||
            ::bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) {
            freeaddrinfo(found);
            return connectError(where, "cannot bind to " + bindAddress);
        }
    }
    auto status = connectWithin(fd, found->ai_addr, found->ai_addrlen, deadline, where);
    freeaddrinfo(found);
    if (!status) return fail(std::move(status).error());
    return client;
}

Expected<RpcClient> RpcClient::connectUnix(const std::string& path, Milliseconds timeout,
                                           std::size_t lineLimit) {
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    if (path.size() >= sizeof address.sun_path) return connectError(path, "path too long");
    std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return connectError(path, std::strerror(errno));
    RpcClient client(fd, lineLimit);
    CUP_TRY(connectWithin(fd, reinterpret_cast<sockaddr*>(&address), sizeof address,
                          Clock::now() + timeout, path));
    return client;
}

Status RpcClient::sendRaw(const std::string& bytes) {
    if (fd_ < 0) return connectError("cupd", "not connected");
    std::size_t sent = 0;
    while (sent < bytes.size()) {
        const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
        if (n < 0) {
            if (errno == EINTR) continue;
            return transportError(ErrorCode::kDeviceUnavailable,
                                  std::string("connection to cupd lost: ") + std::strerror(errno),
                                  "lost");
        }
        sent += static_cast<std::size_t>(n);
    }
    return ok();
}

Expected<std::string> RpcClient::readRawLine(Clock::time_point deadline) {
    for (;;) {
        // The framer remembers how far it has looked for '\n': a long line that arrives in
        // many pieces is scanned once, not again from its start for every piece.
        if (auto line = framer_.nextLine()) return std::move(*line);
        if (framer_.overflowed()) {
            close();
            Error e = transportError(ErrorCode::kDeviceUnavailable,
                                     "cupd sent a line longer than " +
                                         std::to_string(framer_.limit()) +
                                         " bytes, the client's limit; the connection is closed",
                                     "protocol");
            e.data["limit_bytes"] = static_cast<std::int64_t>(framer_.limit());
            return e;
        }
        if (fd_ < 0) {
            return transportError(ErrorCode::kDeviceUnavailable, "not connected to cupd", "lost");
        }
        pollfd p{fd_, POLLIN, 0};
        const int ready = ::poll(&p, 1, remainingMs(deadline));
        if (ready == 0) {
            return transportError(ErrorCode::kTimeout, "cupd did not answer in time", "timeout");
        }
        if (ready < 0 && errno == EINTR) continue;
        char chunk[65536];
        const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            close();
            return transportError(ErrorCode::kDeviceUnavailable, "cupd closed the connection",
                                  "lost");
        }
        framer_.feed(std::string_view(chunk, static_cast<std::size_t>(n)));
    }
}

void RpcClient::skipUnreadable(std::string why) {
    ++unreadable_;
    lastUnreadable_ = std::move(why);
}

Expected<std::string> RpcClient::readLine(Milliseconds timeout) {
    return readRawLine(Clock::now() + timeout);
}

Expected<std::string> RpcClient::exchangeRaw(const std::string& line, Milliseconds timeout) {
    CUP_TRY(sendRaw(line + "\n"));
    const auto deadline = Clock::now() + timeout;
    for (;;) {
        auto got = readRawLine(deadline);
        if (!got) return got;
        Message m = parseMessage(*got);
        if (isEvent(m.value)) {
            if (m.tooDeep) {
                skipUnreadable("an event " + tooDeepMessage());
            } else {
                events_.push_back(std::move(m.value));
            }
            continue;
        }
        return got;
    }
}

bool isTransportError(const Error& error) { return error.data.count("transport") != 0; }

Expected<Json> RpcClient::call(const std::string& method, Json params, Milliseconds timeout) {
    return call(method, std::move(params), timeout, EventHandler());
}

Expected<Json> RpcClient::call(const std::string& method, Json params, Milliseconds timeout,
                               const EventHandler& onEvent) {
    const std::int64_t id = nextId_++;
    Json request = {{"jsonrpc", "2.0"}, {"id", id}, {"method", method}};
    if (!params.is_null()) request["params"] = std::move(params);
    CUP_TRY(sendRaw(request.dump() + "\n"));
    const auto deadline = Clock::now() + timeout;
    const std::size_t unreadableBefore = unreadable_;
    for (;;) {
        auto line = readRawLine(deadline);
        if (!line) {
            Error e = std::move(line).error();
            if (e.code == ErrorCode::kTimeout) {
                e.message = method + ": no answer from cupd within " +
                            std::to_string(timeout.count()) + " ms";
                if (const std::size_t skipped = unreadable_ - unreadableBefore; skipped > 0) {
                    e.message += "; meanwhile it sent " + std::to_string(skipped) +
                                 " line(s) the client could not read (the last: " +
                                 lastUnreadable_ + ")";
                    e.data["unreadable_lines"] = static_cast<std::int64_t>(skipped);
                }
            }
            return e;
        }
        Message m = parseMessage(*line);
        Json& j = m.value;
        if (j.is_discarded()) {
            skipUnreadable("not JSON");
            continue;
        }
        if (!j.is_object()) {
            skipUnreadable("not a JSON object");
            continue;
        }
        if (isEvent(j)) {
            if (m.tooDeep) {
                skipUnreadable("an event " + tooDeepMessage());
            } else if (onEvent) {
                onEvent(j);
            } else {
                events_.push_back(std::move(j));
            }
            continue;
        }
        if (!j.contains("id") || j["id"] != id) {  // a reply to an earlier timed-out call
            if (m.tooDeep) skipUnreadable("a reply " + tooDeepMessage());
            continue;
        }
        if (m.tooDeep) {
            Error e = transportError(ErrorCode::kInternal,
                                     method + ": cupd's reply is " + tooDeepMessage() +
                                         "; the client does not read it",
                                     "protocol");
            e.data["max_nesting"] = static_cast<std::int64_t>(kMaxNesting);
            return e;
        }
        if (j.contains("error")) return errorFromJson(j["error"]);
        // Moved out, not copied: a shot.data result is megabytes.
        if (const auto result = j.find("result"); result != j.end()) return std::move(*result);
        return Json(nullptr);
    }
}

Expected<Json> RpcClient::nextEvent(Milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (events_.empty()) {
        auto line = readRawLine(deadline);
        if (!line) return fail(std::move(line).error());
        Message m = parseMessage(*line);
        if (m.value.is_discarded()) {
            skipUnreadable("not JSON");
        } else if (isEvent(m.value)) {
            if (m.tooDeep) {
                skipUnreadable("an event " + tooDeepMessage());
            } else {
                events_.push_back(std::move(m.value));
            }
        }
    }
    Json e = std::move(events_.front());
    events_.pop_front();
    return e;
}

}  // namespace cup::client

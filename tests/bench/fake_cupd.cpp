#include "fake_cupd.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <stdexcept>

namespace cup::test {

namespace {

using Clock = std::chrono::steady_clock;
constexpr auto kIdleLimit = std::chrono::seconds(60);
constexpr int kPollMs = 50;

}  // namespace

FakeCupd::FakeCupd() {
    listenFd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (listenFd_ < 0) throw std::runtime_error("FakeCupd: socket failed");
    const int yes = 1;
    ::setsockopt(listenFd_, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = 0;  // the kernel picks a free port
    socklen_t length = sizeof address;
    if (::bind(listenFd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 ||
        ::listen(listenFd_, 8) != 0 ||
        ::getsockname(listenFd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
        ::close(listenFd_);
        throw std::runtime_error("FakeCupd: cannot listen on 127.0.0.1");
    }
    port_ = ntohs(address.sin_port);
    thread_ = std::thread([this] { serve(); });
}

FakeCupd::~FakeCupd() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    ::close(listenFd_);
}

void FakeCupd::on(const std::string& method, Handler handler) {
    std::lock_guard lock(mutex_);
    handlers_[method] = std::move(handler);
}

void FakeCupd::onResult(const std::string& method, Json result) {
    on(method, [result](const Json&) {
        Reply r;
        r.result = result;
        return r;
    });
}

void FakeCupd::onError(const std::string& method, int code, const std::string& message, Json data) {
    on(method, [e = error(code, message, std::move(data))](const Json&) {
        Reply r;
        r.error = e;
        return r;
    });
}

std::vector<FakeCupd::Json> FakeCupd::requests() const {
    std::lock_guard lock(mutex_);
    return requests_;
}

FakeCupd::Json FakeCupd::lastParams(const std::string& method) const {
    std::lock_guard lock(mutex_);
    for (auto it = requests_.rbegin(); it != requests_.rend(); ++it) {
        if ((*it)["method"] == method) return (*it)["params"];
    }
    return nullptr;
}

FakeCupd::Json FakeCupd::event(const std::string& topic, std::int64_t seq, Json data) {
    return {{"jsonrpc", "2.0"},
            {"method", "event"},
            {"params",
             {{"topic", topic}, {"seq", seq}, {"time", "2026-01-05T12:00:00Z"}, {"data", data}}}};
}

FakeCupd::Json FakeCupd::error(int code, const std::string& message, Json data) {
    return {{"code", code}, {"message", message}, {"data", std::move(data)}};
}

bool FakeCupd::send(int fd, const Json& message) { return sendBytes(fd, message.dump() + "\n"); }

bool FakeCupd::sendBytes(int fd, const std::string& line) {
    std::size_t sent = 0;
    while (sent < line.size()) {
        const ssize_t n = ::send(fd, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        sent += static_cast<std::size_t>(n);
    }
    return true;
}

void FakeCupd::serve() {
    auto lastActivity = Clock::now();
    while (!stop_ && Clock::now() - lastActivity < kIdleLimit) {
        pollfd p{listenFd_, POLLIN, 0};
        if (::poll(&p, 1, kPollMs) <= 0) continue;
        const int fd = ::accept4(listenFd_, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd < 0) continue;
        serveConnection(fd);
        ::close(fd);
        lastActivity = Clock::now();
    }
}

void FakeCupd::serveConnection(int fd) {
    std::string buffer;
    auto lastActivity = Clock::now();
    while (!stop_ && Clock::now() - lastActivity < kIdleLimit) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, kPollMs) <= 0) continue;
        char chunk[65536];
        const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
        if (n <= 0) return;  // the client closed
        lastActivity = Clock::now();
        buffer.append(chunk, static_cast<std::size_t>(n));
        for (auto nl = buffer.find('\n'); nl != std::string::npos; nl = buffer.find('\n')) {
            const std::string line = buffer.substr(0, nl);
            buffer.erase(0, nl + 1);
            const Json request = Json::parse(line, nullptr, false);
            if (request.is_discarded() || !request.is_object()) {
                send(
                    fd,
                    {{"jsonrpc", "2.0"}, {"id", nullptr}, {"error", error(-32700, "parse error")}});
                continue;
            }
            const std::string method = request.value("method", "");
            Handler handler;
            {
                std::lock_guard lock(mutex_);
                requests_.push_back({{"method", method},
                                     {"params", request.value("params", Json(nullptr))},
                                     {"id", request.value("id", Json(nullptr))}});
                if (auto it = handlers_.find(method); it != handlers_.end()) handler = it->second;
            }
            Reply reply;
            if (handler) {
                reply = handler(request.value("params", Json(nullptr)));
            } else {
                reply.error = error(-32601, "method not found: '" + method + "'",
                                    {{"method", method}, {"name", "method_not_found"}});
            }
            for (const auto& e : reply.eventsBefore) send(fd, e);
            for (const auto& bytes : reply.rawBefore) sendBytes(fd, bytes);
            if (reply.answer && !reply.rawAnswer.empty()) {
                std::string raw = reply.rawAnswer;
                if (const auto at = raw.find("$ID"); at != std::string::npos) {
                    raw.replace(at, 3, request.value("id", Json(nullptr)).dump());
                }
                sendBytes(fd, raw);
            } else if (reply.answer) {
                Json response = {{"jsonrpc", "2.0"}, {"id", request.value("id", Json(nullptr))}};
                if (reply.error) {
                    response["error"] = *reply.error;
                } else {
                    response["result"] = reply.result;
                }
                send(fd, response);
            }
            for (const auto& e : reply.eventsAfter) send(fd, e);
            if (reply.closeAfter) return;
        }
    }
}

}  // namespace cup::test

#include "remoteex_connection.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

#include <spdlog/spdlog.h>

namespace cup::drivers::remoteex {

namespace {

Error unreachable(const std::string& where, const std::string& why) {
    Error e{ErrorCode::kDeviceUnavailable, "RemoteEx at " + where + ": " + why, {}};
    e.data["address"] = where;
    return e;
}

Error broken(const std::string& why) {
    return Error{ErrorCode::kDeviceFault, "RemoteEx connection: " + why, {}};
}

// RemoteEx speaks ASCII: any other byte a unit sends (line noise, a wrong baud rate on the
// serial side of its bridge) is shown as \xNN, so that an error message quoting the line is
// text a client can print and a JSON writer can take.
std::string printable(std::string_view line) {
    static constexpr char kHex[] = "0123456789abcdef";
    std::string out;
    out.reserve(line.size());
    for (const char c : line) {
        const auto byte = static_cast<unsigned char>(c);
        if (byte >= 0x20 && byte < 0x7f) {
            out.push_back(c);
        } else {
            out += "\\x";
            out.push_back(kHex[byte >> 4]);
            out.push_back(kHex[byte & 0xf]);
        }
    }
    return out;
}

int pollMilliseconds(Deadline deadline) {
    return static_cast<int>(remaining(deadline).count());
}

// A non-blocking connect bounded by the deadline.
Expected<int> connectTo(const std::string& host, std::uint16_t port, Deadline deadline) {
    const std::string where = host + ":" + std::to_string(port);
    sockaddr_in server{};
    server.sin_family = AF_INET;
    server.sin_port = htons(port);
    if (inet_pton(AF_INET, host.c_str(), &server.sin_addr) != 1) {
        return fail(Error::invalidParams("host", "an IPv4 address", host));
    }
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) return fail(unreachable(where, std::strerror(errno)));
    if (::connect(fd, reinterpret_cast<sockaddr*>(&server), sizeof server) != 0 &&
        errno != EINPROGRESS) {
        const std::string why = std::strerror(errno);
        ::close(fd);
        return fail(unreachable(where, why));
    }
    pollfd writable{fd, POLLOUT, 0};
    if (::poll(&writable, 1, pollMilliseconds(deadline)) <= 0) {
        ::close(fd);
        return fail(unreachable(where, "no connection within the timeout"));
    }
    int error = 0;
    socklen_t length = sizeof error;
    ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &length);
    if (error != 0) {
        ::close(fd);
        return fail(unreachable(where, std::strerror(error)));
    }
    const int noDelay = 1;  // one short line per command: do not let Nagle hold it back
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &noDelay, sizeof noDelay);
    return fd;
}

// Reads the server's first line; `extra` keeps what came after it.
Expected<std::string> readGreeting(int fd, Deadline deadline, const std::string& where,
                                   std::string& extra) {
    LineSplitter lines;
    std::array<char, 256> buffer{};
    for (;;) {
        if (auto line = lines.next()) {
            extra = lines.takeRest();
            return *line;
        }
        if (lines.pendingBytes() > 1024) return fail(unreachable(where, "no greeting line"));
        pollfd readable{fd, POLLIN, 0};
        if (::poll(&readable, 1, pollMilliseconds(deadline)) <= 0) {
            return fail(unreachable(where, "no greeting within the timeout"));
        }
        const ssize_t got = ::recv(fd, buffer.data(), buffer.size(), 0);
        if (got <= 0) return fail(unreachable(where, "closed before its greeting"));
        lines.append(std::string_view(buffer.data(), static_cast<std::size_t>(got)));
    }
}

Expected<int> openGreeted(const std::string& host, std::uint16_t port, std::string_view greeting,
                          Deadline deadline, std::string& extra) {
    auto fd = connectTo(host, port, deadline);
    if (!fd) return fd;
    const std::string where = host + ":" + std::to_string(port);
    auto line = readGreeting(*fd, deadline, where, extra);
    if (!line || *line != greeting) {
        ::close(*fd);
        if (!line) return fail(std::move(line).error());
        return fail(unreachable(where, "not a RemoteEx server: it greeted '" + printable(*line) +
                                           "' instead of '" + std::string(greeting) + "'"));
    }
    return fd;
}

}  // namespace

Connection::Connection(int commandFd, int dataFd, MessageHandler onMessage,
                       ClosedHandler onClosed)
    : commandFd_(commandFd),
      dataFd_(dataFd),
      onMessage_(std::move(onMessage)),
      onClosed_(std::move(onClosed)) {}

Expected<std::unique_ptr<Connection>> Connection::open(const std::string& host, std::uint16_t port,
                                                       std::uint16_t dataPort, Deadline deadline,
                                                       MessageHandler onMessage,
                                                       ClosedHandler onClosed) {
    std::string extra;
    auto command = openGreeted(host, port, kGreeting, deadline, extra);
    if (!command) return fail(std::move(command).error());
    int data = -1;
    if (dataPort != 0) {
        std::string ignored;
        auto opened = openGreeted(host, dataPort, kDataGreeting, deadline, ignored);
        if (!opened) {
            ::close(*command);
            return fail(std::move(opened).error());
        }
        data = *opened;
    }
    std::unique_ptr<Connection> connection(
        new Connection(*command, data, std::move(onMessage), std::move(onClosed)));
    connection->leftover_ = std::move(extra);
    connection->receiver_ = std::thread([raw = connection.get()] { raw->receiveLoop(); });
    return connection;
}

Connection::~Connection() {
    shuttingDown_.store(true);
    ::shutdown(commandFd_, SHUT_RDWR);  // wakes the receive thread
    if (receiver_.joinable()) receiver_.join();
    ::close(commandFd_);
    if (dataFd_ >= 0) ::close(dataFd_);
}

bool Connection::closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
}

void Connection::closeWith(const std::string& why) {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (closed_) return;
        closed_ = true;
        closedWhy_ = why;
    }
    arrived_.notify_all();
    if (!shuttingDown_.load() && onClosed_) onClosed_(why);
}

void Connection::receiveLoop() {
    pthread_setname_np(pthread_self(), "cup-remoteex");
    try {
        LineSplitter lines;
        lines.append(leftover_);
        std::array<char, 4096> buffer{};
        for (;;) {
            while (auto line = lines.next()) {
                if (line->empty()) continue;
                std::optional<Reply> reply = parseReply(*line);
                if (reply && isAsynchronous(reply->code)) {
                    if (onMessage_) {
                        onMessage_(StreakUnitMessage{reply->code, reply->name, reply->values,
                                                     Clock::now()});
                    }
                    continue;
                }
                {
                    std::lock_guard<std::mutex> lock(mutex_);
                    inbox_.push_back(Incoming{std::move(reply), *line});
                    if (inbox_.size() > 64) inbox_.pop_front();  // nobody is asking: stale
                }
                arrived_.notify_all();
            }
            pollfd readable{commandFd_, POLLIN, 0};
            if (::poll(&readable, 1, -1) < 0 && errno != EINTR) {
                closeWith(std::string("poll failed: ") + std::strerror(errno));
                return;
            }
            const ssize_t got = ::recv(commandFd_, buffer.data(), buffer.size(), 0);
            if (got == 0) {
                closeWith("the server closed the connection");
                return;
            }
            if (got < 0) {
                if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
                closeWith(std::string("receive failed: ") + std::strerror(errno));
                return;
            }
            lines.append(std::string_view(buffer.data(), static_cast<std::size_t>(got)));
        }
    } catch (const std::exception& e) {
        spdlog::error("RemoteEx receive thread: {}", e.what());
        closeWith(std::string("receive thread failed: ") + e.what());
    } catch (...) {
        spdlog::error("RemoteEx receive thread: unknown exception");
        closeWith("receive thread failed");
    }
}

Expected<Reply> Connection::request(const Command& command, Deadline deadline) {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (closed_) return fail(broken(closedWhy_));
        // Whatever is waiting now answers nothing we asked (a reply after a timeout, or a
        // duplicate): it must not be taken for the answer to this command.
        staleReplies_.fetch_add(inbox_.size());
        inbox_.clear();
    }
    const std::string line = formatCommand(command);
    std::size_t sent = 0;
    while (sent < line.size()) {
        const ssize_t n = ::send(commandFd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
        if (n > 0) {
            sent += static_cast<std::size_t>(n);
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
            pollfd writable{commandFd_, POLLOUT, 0};
            if (::poll(&writable, 1, pollMilliseconds(deadline)) <= 0) {
                return fail(Error{ErrorCode::kTimeout, "RemoteEx: cannot send " + command.name +
                                                           " within the timeout", {}});
            }
            continue;
        }
        return fail(broken(std::string("send failed: ") + std::strerror(errno)));
    }

    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
        arrived_.wait_until(lock, deadline, [this] { return closed_ || !inbox_.empty(); });
        while (!inbox_.empty()) {
            Incoming incoming = std::move(inbox_.front());
            inbox_.pop_front();
            if (!incoming.reply) {
                Error e = broken("protocol error: '" + printable(incoming.line) +
                                 "' is not a RemoteEx reply");
                e.data["line"] = printable(incoming.line);
                return fail(std::move(e));
            }
            if (sameName(incoming.reply->name, command.name)) return std::move(*incoming.reply);
            staleReplies_.fetch_add(1);  // an answer to some other command
        }
        if (closed_) return fail(broken(closedWhy_));
        if (Clock::now() >= deadline) {
            Error e{ErrorCode::kTimeout, "RemoteEx: no reply to " + command.name, {}};
            e.data["command"] = command.name;
            return fail(std::move(e));
        }
    }
}

}  // namespace cup::drivers::remoteex

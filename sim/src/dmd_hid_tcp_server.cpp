// The hid-tcp server (dmd_hid_tcp_server.h): POSIX sockets and one thread with a wake-up pipe,
// so that destroying the server stops it at once whatever it is waiting for.

#include <cup/sim/dmd_hid_tcp_server.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <thread>

#include <spdlog/spdlog.h>

#include "protocol/hid_tcp_wire.h"

namespace cup::sim {
namespace {

using drivers::Clock;

// How often a waiting client loop looks at the emulator for an unplug it must act on.
constexpr int kFaultPollMs = 20;
constexpr std::size_t kReceiveFrames = 64;

std::string errnoText(int error) { return std::strerror(error); }

}  // namespace

struct DmdHidTcpServer::Impl {
    Impl(Dlpc900Emulator& e, std::string a) : emulator(e), address(std::move(a)) {}

    ~Impl() {
        for (int fd : {listenFd, wakeRead, wakeWrite}) {
            if (fd >= 0) ::close(fd);
        }
    }

    void run() {
        try {
            while (!stopping.load()) {
                pollfd fds[2] = {{listenFd, POLLIN, 0}, {wakeRead, POLLIN, 0}};
                if (::poll(fds, 2, -1) < 0) {
                    if (errno == EINTR) continue;
                    spdlog::error("hid-tcp {}:{}: poll failed: {}", address, port, errnoText(errno));
                    return;
                }
                if (fds[1].revents != 0) return;
                if ((fds[0].revents & POLLIN) == 0) continue;
                const int client = ::accept4(listenFd, nullptr, nullptr, SOCK_CLOEXEC);
                if (client < 0) continue;
                serve(client);
                ::close(client);
            }
        } catch (const std::exception& e) {
            spdlog::error("hid-tcp {}:{}: server thread stopped: {}", address, port, e.what());
        } catch (...) {
            spdlog::error("hid-tcp {}:{}: server thread stopped by an unknown exception", address,
                          port);
        }
    }

    void serve(int fd) {
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        const auto connection = emulator.openConnection();
        if (!connection) {
            spdlog::info("hid-tcp {}:{}: refused a client: the emulated DMD is unplugged", address,
                         port);
            return;
        }
        ++clients;
        std::vector<std::uint8_t> buffer(kReceiveFrames * hidtcp::kFrameBytes);
        std::size_t have = 0;
        while (!stopping.load()) {
            if (!emulator.connectionAlive(*connection)) return;  // unplugged: drop the client
            dlpc900::InputReport reply{};
            while (emulator.takeDueReply(*connection, reply)) {
                const auto frame = hidtcp::frameOf(reply);
                if (!sendAll(fd, frame.data(), frame.size())) return;
            }
            int waitMs = kFaultPollMs;
            if (const auto due = emulator.nextReplyDue(*connection)) {
                const auto until = std::chrono::ceil<drivers::Milliseconds>(*due - Clock::now());
                waitMs = static_cast<int>(std::clamp<std::int64_t>(until.count(), 0, kFaultPollMs));
            }
            pollfd fds[2] = {{fd, POLLIN, 0}, {wakeRead, POLLIN, 0}};
            const int ready = ::poll(fds, 2, waitMs);
            if (ready < 0 && errno != EINTR) return;
            if (ready <= 0) continue;
            if (fds[1].revents != 0) return;
            const ssize_t got = ::recv(fd, buffer.data() + have, buffer.size() - have, 0);
            if (got == 0) return;  // the client left
            if (got < 0) {
                if (errno == EINTR || errno == EAGAIN) continue;
                return;
            }
            have += static_cast<std::size_t>(got);
            std::size_t used = 0;
            for (; have - used >= hidtcp::kFrameBytes; used += hidtcp::kFrameBytes) {
                const std::uint8_t* frame = buffer.data() + used;
                if (!hidtcp::isFrame(frame)) {
                    spdlog::warn("hid-tcp {}:{}: dropped a client that does not speak hid-tcp",
                                 address, port);
                    return;
                }
                if (!emulator.hostWrite(*connection, hidtcp::outputReportOf(frame))) return;
            }
            std::copy(buffer.begin() + static_cast<std::ptrdiff_t>(used),
                      buffer.begin() + static_cast<std::ptrdiff_t>(have), buffer.begin());
            have -= used;
        }
    }

    bool sendAll(int fd, const std::uint8_t* data, std::size_t size) {
        while (size > 0) {
            pollfd fds[2] = {{fd, POLLOUT, 0}, {wakeRead, POLLIN, 0}};
            if (::poll(fds, 2, -1) < 0) {
                if (errno == EINTR) continue;
                return false;
            }
            if (fds[1].revents != 0) return false;
            const ssize_t sent = ::send(fd, data, size, MSG_NOSIGNAL | MSG_DONTWAIT);
            if (sent < 0) {
                if (errno == EINTR || errno == EAGAIN) continue;
                return false;
            }
            data += sent;
            size -= static_cast<std::size_t>(sent);
        }
        return true;
    }

    Dlpc900Emulator& emulator;
    std::string address;
    std::uint16_t port = 0;
    int listenFd = -1;
    int wakeRead = -1;
    int wakeWrite = -1;
    std::atomic<bool> stopping{false};
    std::atomic<std::uint64_t> clients{0};
    std::thread thread;
};

Expected<std::unique_ptr<DmdHidTcpServer>> DmdHidTcpServer::start(Dlpc900Emulator& emulator,
                                                                  DmdHidTcpServerConfig config) {
    in_addr host{};
    if (::inet_pton(AF_INET, config.address.c_str(), &host) != 1 ||
        (ntohl(host.s_addr) >> 24) != 127) {
        return Error::invalidParams("address", "a loopback IPv4 address (127.x.y.z)",
                                    config.address,
                                    "hid-tcp serves loopback only; " + config.address +
                                        " is not a 127.x.y.z address");
    }
    auto impl = std::make_unique<Impl>(emulator, config.address);
    const std::string where = config.address + ":" + std::to_string(config.port);
    impl->listenFd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (impl->listenFd < 0) {
        return Error{ErrorCode::kDeviceUnavailable,
                     "hid-tcp " + where + ": cannot create a socket: " + errnoText(errno), {}};
    }
    const int one = 1;
    ::setsockopt(impl->listenFd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in bindTo{};
    bindTo.sin_family = AF_INET;
    bindTo.sin_addr = host;
    bindTo.sin_port = htons(config.port);
    if (::bind(impl->listenFd, reinterpret_cast<const sockaddr*>(&bindTo), sizeof bindTo) != 0) {
        const int error = errno;
        Error e{ErrorCode::kDeviceUnavailable,
                "hid-tcp " + where + ": cannot listen: " +
                    (error == EADDRINUSE ? where + " is already in use (another cupd-sim?)"
                                         : errnoText(error)),
                {}};
        e.data["address"] = config.address;
        e.data["port"] = static_cast<std::int64_t>(config.port);
        return e;
    }
    if (::listen(impl->listenFd, 4) != 0) {
        return Error{ErrorCode::kDeviceUnavailable,
                     "hid-tcp " + where + ": listen failed: " + errnoText(errno), {}};
    }
    sockaddr_in bound{};
    socklen_t boundSize = sizeof bound;
    ::getsockname(impl->listenFd, reinterpret_cast<sockaddr*>(&bound), &boundSize);
    impl->port = ntohs(bound.sin_port);
    int wake[2];
    if (::pipe2(wake, O_CLOEXEC | O_NONBLOCK) != 0) {
        return Error{ErrorCode::kInternal, "hid-tcp: cannot create a pipe: " + errnoText(errno), {}};
    }
    impl->wakeRead = wake[0];
    impl->wakeWrite = wake[1];
    Impl* running = impl.get();
    impl->thread = std::thread([running] { running->run(); });
    spdlog::info("hid-tcp: DLPC900 emulator on {}:{}", impl->address, impl->port);
    return std::unique_ptr<DmdHidTcpServer>(new DmdHidTcpServer(std::move(impl)));
}

DmdHidTcpServer::DmdHidTcpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

DmdHidTcpServer::~DmdHidTcpServer() {
    impl_->stopping.store(true);
    const char byte = 1;
    [[maybe_unused]] const auto written = ::write(impl_->wakeWrite, &byte, 1);
    if (impl_->thread.joinable()) impl_->thread.join();
}

const std::string& DmdHidTcpServer::address() const { return impl_->address; }
std::uint16_t DmdHidTcpServer::port() const { return impl_->port; }
std::uint64_t DmdHidTcpServer::clientsServed() const { return impl_->clients.load(); }

}  // namespace cup::sim

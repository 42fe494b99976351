#include <cup/sim/streak_unit_server.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include <spdlog/spdlog.h>

#include "streak_unit_model.h"

namespace cup::sim {

namespace {

namespace rx = remoteex;
using Clock = std::chrono::steady_clock;

constexpr std::chrono::milliseconds kIdlePoll{50};
// Line noise as a unit behind a bad serial link sends it: bytes that are neither ASCII nor
// UTF-8 (0xff 0xfe), which every layer that quotes the line must survive.
constexpr const char* kNotRemoteEx = "#simulated protocol error: \xff\xfe is no RemoteEx reply\r";

// A knob with a count: -1 hits every command, n > 0 the next n, 0 none.
bool consume(std::int64_t& count) {
    if (count == 0) return false;
    if (count > 0) --count;
    return true;
}

Expected<int> listenOn(const std::string& host, std::uint16_t port, std::uint16_t& bound) {
    const std::string where = host + ":" + std::to_string(port);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(port);
    if (inet_pton(AF_INET, host.c_str(), &address.sin_addr) != 1) {
        return fail(Error::invalidParams("host", "an IPv4 address", host));
    }
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    const int yes = 1;
    if (fd < 0 || ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes) != 0 ||
        ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 ||
        ::listen(fd, 8) != 0) {
        const std::string why = std::strerror(errno);
        if (fd >= 0) ::close(fd);
        Error e{ErrorCode::kDeviceUnavailable,
                "simulated streak unit: cannot listen on " + where + ": " + why +
                    (errno == EADDRINUSE ? " (the port is taken: choose another, or 0)" : ""),
                {}};
        e.data["address"] = where;
        return fail(std::move(e));
    }
    socklen_t length = sizeof address;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
    bound = ntohs(address.sin_port);
    return fd;
}

}  // namespace

struct StreakUnitServer::Impl {
    struct Outgoing {
        Clock::time_point due;
        std::string bytes;
    };
    struct Client {
        int fd = -1;
        bool dataPort = false;
        rx::LineReader lines;
        std::string lastReply;
        std::deque<Outgoing> outbox;
    };

    explicit Impl(const StreakUnitServerConfig& serverConfig)
        : config(serverConfig), model(serverConfig) {}

    void run();
    void serve();
    void accept(int listener, bool dataPort);
    void receive(Client& client);
    void answer(Client& client, std::string_view line);
    void flush(Client& client);
    void queue(Client& client, std::string bytes, Clock::time_point due);
    void wake() const {
        const std::uint64_t one = 1;
        [[maybe_unused]] const auto written = ::write(wakeFd, &one, sizeof one);
    }

    const StreakUnitServerConfig config;
    int commandListener = -1;
    int dataListener = -1;
    int wakeFd = -1;
    std::uint16_t port = 0;
    std::uint16_t dataPort = 0;
    std::atomic<bool> stopping{false};
    std::atomic<std::uint64_t> commands{0};
    std::atomic<std::size_t> clientCount{0};

    mutable std::mutex mutex;  // model, faults and the requests below
    StreakUnitModel model;
    StreakUnitServerFaults faults;
    bool dropClients = false;
    std::vector<std::string> asyncLines;
    std::deque<std::string> log;

    std::vector<Client> clients;  // the server thread only
    std::thread thread;
};

void StreakUnitServer::Impl::run() {
    pthread_setname_np(pthread_self(), "cup-sim-streak");
    try {
        serve();
    } catch (const std::exception& e) {
        spdlog::error("simulated streak unit stopped: {}", e.what());
    } catch (...) {
        spdlog::error("simulated streak unit stopped on an unknown exception");
    }
}

void StreakUnitServer::Impl::serve() {
    while (!stopping.load()) {
        std::vector<pollfd> waiting{{wakeFd, POLLIN, 0},
                                    {commandListener, POLLIN, 0},
                                    {dataListener, POLLIN, 0}};
        auto timeout = kIdlePoll;
        const auto now = Clock::now();
        for (const Client& client : clients) {
            waiting.push_back({client.fd, POLLIN, 0});
            if (!client.outbox.empty()) {
                const auto until = std::chrono::duration_cast<std::chrono::milliseconds>(
                    client.outbox.front().due - now);
                timeout = std::max(std::chrono::milliseconds{0}, std::min(timeout, until));
            }
        }
        ::poll(waiting.data(), waiting.size(), static_cast<int>(timeout.count()));
        if (waiting[0].revents & POLLIN) {
            std::uint64_t drained = 0;
            [[maybe_unused]] const auto got = ::read(wakeFd, &drained, sizeof drained);
        }

        bool drop = false;
        std::vector<std::string> broadcast;
        {
            std::lock_guard<std::mutex> lock(mutex);
            drop = std::exchange(dropClients, false);
            broadcast.swap(asyncLines);
        }
        if (drop) {
            for (Client& client : clients) ::close(client.fd);
            clients.clear();
        }
        if (waiting[1].revents & POLLIN) accept(commandListener, false);
        if (waiting[2].revents & POLLIN) accept(dataListener, true);
        for (Client& client : clients) {
            if (client.dataPort) continue;
            for (const std::string& line : broadcast) queue(client, line, Clock::now());
        }
        // Only the clients that were polled: accept() may have added more since.
        for (std::size_t i = 0; !drop && i + 3 < waiting.size() && i < clients.size(); ++i) {
            if (waiting[i + 3].revents & (POLLIN | POLLHUP | POLLERR)) receive(clients[i]);
        }
        for (Client& client : clients) flush(client);
        clients.erase(std::remove_if(clients.begin(), clients.end(),
                                     [](const Client& c) { return c.fd < 0; }),
                      clients.end());
        clientCount.store(clients.size());
    }
    for (Client& client : clients) {
        if (client.fd >= 0) ::close(client.fd);
    }
    clients.clear();
}

void StreakUnitServer::Impl::accept(int listener, bool isDataPort) {
    for (;;) {
        const int fd = ::accept4(listener, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) return;
        const int noDelay = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &noDelay, sizeof noDelay);
        Client client;
        client.fd = fd;
        client.dataPort = isDataPort;
        const std::string greeting =
            std::string(isDataPort ? rx::kDataGreeting : rx::kCommandGreeting) + rx::kLineEnd;
        queue(client, greeting, Clock::now());
        clients.push_back(std::move(client));
    }
}

void StreakUnitServer::Impl::receive(Client& client) {
    std::array<char, 4096> buffer{};
    for (;;) {
        const ssize_t got = ::recv(client.fd, buffer.data(), buffer.size(), 0);
        if (got == 0 || (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
            ::close(client.fd);
            client.fd = -1;
            return;
        }
        if (got < 0) return;
        if (client.dataPort) continue;  // the data port only greets
        client.lines.add(std::string_view(buffer.data(), static_cast<std::size_t>(got)));
        while (auto line = client.lines.line()) {
            if (!line->empty()) answer(client, *line);
        }
    }
}

void StreakUnitServer::Impl::answer(Client& client, std::string_view line) {
    commands.fetch_add(1);
    std::lock_guard<std::mutex> lock(mutex);
    log.emplace_back(line);
    if (log.size() > 64) log.pop_front();
    if (consume(faults.noReply)) return;
    StreakUnitReply reply;
    if (faults.failWith != 0 && consume(faults.failCount)) {
        auto parsed = rx::parseRequest(line);
        reply = StreakUnitReply{faults.failWith, parsed ? parsed->name : "Unknown", {}};
    } else {
        reply = model.handle(line);
    }
    const std::string replyLine = rx::replyLine(reply.code, reply.name, reply.values);
    auto due = Clock::now();
    if (faults.latency.count() > 0 && consume(faults.latencyCount)) due += faults.latency;
    if (consume(faults.staleReply) && !client.lastReply.empty()) queue(client, client.lastReply, due);
    queue(client, consume(faults.protocolError) ? std::string(kNotRemoteEx) : replyLine, due);
    client.lastReply = replyLine;
}

void StreakUnitServer::Impl::queue(Client& client, std::string bytes, Clock::time_point due) {
    // Replies leave in the order of their commands, whatever the latency knob did meanwhile.
    if (!client.outbox.empty()) due = std::max(due, client.outbox.back().due);
    client.outbox.push_back(Outgoing{due, std::move(bytes)});
}

void StreakUnitServer::Impl::flush(Client& client) {
    const auto now = Clock::now();
    while (client.fd >= 0 && !client.outbox.empty() && client.outbox.front().due <= now) {
        const std::string& bytes = client.outbox.front().bytes;
        const ssize_t sent = ::send(client.fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
        if (sent != static_cast<ssize_t>(bytes.size())) {
            ::close(client.fd);  // a client that does not read is dropped, not waited for
            client.fd = -1;
            return;
        }
        client.outbox.pop_front();
    }
}

StreakUnitServer::StreakUnitServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

StreakUnitServer::~StreakUnitServer() {
    impl_->stopping.store(true);
    impl_->wake();
    if (impl_->thread.joinable()) impl_->thread.join();
    ::close(impl_->commandListener);
    ::close(impl_->dataListener);
    ::close(impl_->wakeFd);
}

Expected<std::unique_ptr<StreakUnitServer>> StreakUnitServer::start(StreakUnitServerConfig config) {
    if (config.timeRanges.empty()) {
        return fail(Error::invalidParams("time_ranges", "at least one", std::string("none")));
    }
    bool known = false;
    for (const std::string& spelling : config.timeRanges) {
        const auto seconds = rx::secondsOfTimeRange(spelling);
        if (!seconds) return fail(Error::invalidParams("time_ranges", "like '500 ps'", spelling));
        known = known || std::fabs(*seconds - config.initial.timeRange) <=
                             1e-6 * config.initial.timeRange;
    }
    if (!known) {
        return fail(Error::invalidParams("initial.time_range", "one of time_ranges",
                                         rx::spellTimeRange(config.initial.timeRange)));
    }
    auto impl = std::make_unique<Impl>(config);
    auto command = listenOn(config.host, config.port, impl->port);
    if (!command) return fail(std::move(command).error());
    impl->commandListener = *command;
    auto data = listenOn(config.host, config.dataPort, impl->dataPort);
    if (!data) {
        ::close(impl->commandListener);
        return fail(std::move(data).error());
    }
    impl->dataListener = *data;
    impl->wakeFd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    Impl* raw = impl.get();
    impl->thread = std::thread([raw] { raw->run(); });
    spdlog::info("simulated streak unit: RemoteEx on {}:{} (data port {})", config.host,
                 impl->port, impl->dataPort);
    return std::unique_ptr<StreakUnitServer>(new StreakUnitServer(std::move(impl)));
}

std::uint16_t StreakUnitServer::port() const { return impl_->port; }
std::uint16_t StreakUnitServer::dataPort() const { return impl_->dataPort; }
const std::string& StreakUnitServer::host() const { return impl_->config.host; }

StreakSettings StreakUnitServer::settings() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->model.settings();
}

bool StreakUnitServer::applicationStarted() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->model.applicationStarted();
}

std::uint64_t StreakUnitServer::commandsReceived() const { return impl_->commands.load(); }
std::vector<std::string> StreakUnitServer::commandLog() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return {impl_->log.begin(), impl_->log.end()};
}

std::size_t StreakUnitServer::connectedClients() const { return impl_->clientCount.load(); }

void StreakUnitServer::setLatency(std::chrono::milliseconds latency, std::int64_t count) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->faults.latency = latency;
    impl_->faults.latencyCount = count;
}

void StreakUnitServer::dropReplies(std::int64_t count) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->faults.noReply = count;
}

void StreakUnitServer::sendProtocolErrors(std::int64_t count) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->faults.protocolError = count;
}

void StreakUnitServer::sendStaleReplies(std::int64_t count) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->faults.staleReply = count;
}

void StreakUnitServer::failNext(int code, std::int64_t count) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->faults.failWith = code;
    impl_->faults.failCount = count;
}

void StreakUnitServer::disconnectClients() {
    {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        impl_->dropClients = true;
    }
    impl_->wake();
}

void StreakUnitServer::clearFaults() {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->faults = StreakUnitServerFaults{};
}

StreakUnitServerFaults StreakUnitServer::faults() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->faults;
}

void StreakUnitServer::sendAsync(int code, const std::string& name,
                                 const std::vector<std::string>& values) {
    {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        impl_->asyncLines.push_back(rx::replyLine(code, name, values));
    }
    impl_->wake();
}

}  // namespace cup::sim

#include <cup/sim/stage_simulator.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <modbus.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <deque>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "stage_controller.h"

namespace cup::sim {
namespace {

using Clock = StageClock;

// A client that sends half a frame is dropped after this long rather than holding up the rest.
constexpr std::uint32_t kByteTimeoutUs = 100000;

// Bytes of the MBAP header in front of the function code.
constexpr int kTcpHeaderLength = 7;

// A reply on its way to one client.
struct Outgoing {
    std::vector<std::uint8_t> bytes;
    Clock::time_point due;
    bool heldForNextRequest = false;  // a stale reply, released by the client's next request
};

struct Client {
    int fd = -1;
    std::deque<Outgoing> queue;
};

std::uint16_t word(const std::uint8_t* p) {
    return static_cast<std::uint16_t>((static_cast<unsigned>(p[0]) << 8U) | p[1]);
}

RegisterRequest parse(const std::uint8_t* frame, int length) {
    RegisterRequest r;
    if (length < kTcpHeaderLength + 1) return r;
    const std::uint8_t* pdu = frame + kTcpHeaderLength;
    const int pduLength = length - kTcpHeaderLength;
    switch (pdu[0]) {
        case MODBUS_FC_READ_HOLDING_REGISTERS:
            if (pduLength >= 5) {
                r.kind = RegisterRequest::Kind::kRead;
                r.address = word(pdu + 1);
                r.count = word(pdu + 3);
            }
            break;
        case MODBUS_FC_WRITE_SINGLE_REGISTER:
            if (pduLength >= 5) {
                r.kind = RegisterRequest::Kind::kWrite;
                r.address = word(pdu + 1);
                r.count = 1;
                r.values = {word(pdu + 3)};
            }
            break;
        case MODBUS_FC_WRITE_MULTIPLE_REGISTERS:
            if (pduLength >= 6) {
                r.kind = RegisterRequest::Kind::kWrite;
                r.address = word(pdu + 1);
                r.count = word(pdu + 3);
                const int bytes = pdu[5];
                for (int i = 0; i + 1 < bytes && 6 + i + 1 < pduLength; i += 2) {
                    r.values.push_back(word(pdu + 6 + i));
                }
            }
            break;
        case MODBUS_FC_MASK_WRITE_REGISTER:
        case MODBUS_FC_WRITE_AND_READ_REGISTERS:
            r.kind = RegisterRequest::Kind::kUnsupported;
            break;
        default:
            break;
    }
    return r;
}

bool isLoopback(const std::string& address) {
    in_addr parsed{};
    if (inet_pton(AF_INET, address.c_str(), &parsed) != 1) return false;
    return (ntohl(parsed.s_addr) >> 24U) == 127U;
}

}  // namespace

struct StageSimulator::Impl {
    explicit Impl(StageSimulatorConfig config) : config_(std::move(config)), controller_(config_) {}
    ~Impl();

    Status listen();
    void run() noexcept;
    void serveLoop();
    void acceptClient();
    bool receiveFrom(Client& client);  // false: drop the client
    std::vector<std::uint8_t> capture(const std::function<void()>& send);
    void sendDue(Clock::time_point now);
    void drop(std::size_t index);

    StageSimulatorConfig config_;
    StageController controller_;
    StageFaults faults_;

    modbus_t* context_ = nullptr;
    modbus_mapping_t mapping_{};
    int listenFd_ = -1;
    int wakeRead_ = -1;
    int wakeWrite_ = -1;
    // libmodbus writes its replies into one end; the server takes them from the other, so that
    // a reply can be delayed, held back, garbled or lost before it reaches the client.
    int captureWrite_ = -1;
    int captureRead_ = -1;
    std::vector<Client> clients_;  // server thread only
    std::atomic<std::size_t> clientCount_{0};
    std::atomic<bool> stopping_{false};
    std::thread thread_;
};

StageSimulator::Impl::~Impl() {
    stopping_ = true;
    if (wakeWrite_ >= 0) {
        const char byte = 1;
        [[maybe_unused]] const auto n = ::write(wakeWrite_, &byte, 1);
    }
    if (thread_.joinable()) thread_.join();
    for (const Client& c : clients_) ::close(c.fd);
    for (int fd : {listenFd_, wakeRead_, wakeWrite_, captureWrite_, captureRead_}) {
        if (fd >= 0) ::close(fd);
    }
    if (context_ != nullptr) {
        modbus_set_socket(context_, -1);  // the sockets are ours, closed above
        modbus_free(context_);
    }
}

Status StageSimulator::Impl::listen() {
    const std::string where = config_.address + ":" + std::to_string(config_.port);
    if (!isLoopback(config_.address)) {
        return fail(Error::invalidParams("address", "a loopback IPv4 address (127.0.0.0/8)",
                                         config_.address));
    }
    if (config_.port < 0 || config_.port > 65535) {
        return fail(Error::invalidParams("port", "0..65535 (0 = any free port)",
                                         static_cast<std::int64_t>(config_.port)));
    }
    CUP_TRY(stage::validate(config_.map));
    context_ = modbus_new_tcp(config_.address.c_str(), config_.port);
    if (context_ == nullptr) {
        return fail(Error::internal("stage simulator: modbus_new_tcp(" + where +
                                    "): " + modbus_strerror(errno)));
    }
    modbus_set_byte_timeout(context_, 0, kByteTimeoutUs);
    listenFd_ = modbus_tcp_listen(context_, config_.maxClients);
    if (listenFd_ < 0) {
        return fail(Error::internal(
            "stage simulator cannot listen on " + where + ": " + std::strerror(errno) +
            (errno == EADDRINUSE ? " (another server holds that port)" : "")));
    }
    sockaddr_in bound{};
    socklen_t length = sizeof bound;
    if (getsockname(listenFd_, reinterpret_cast<sockaddr*>(&bound), &length) == 0) {
        config_.port = ntohs(bound.sin_port);
    }
    std::array<int, 2> wake{};
    std::array<int, 2> pair{};
    if (pipe2(wake.data(), O_CLOEXEC) != 0 ||
        socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, pair.data()) != 0) {
        return fail(Error::internal(std::string("stage simulator: ") + std::strerror(errno)));
    }
    wakeRead_ = wake[0];
    wakeWrite_ = wake[1];
    captureWrite_ = pair[0];
    captureRead_ = pair[1];
    mapping_.nb_registers = stage::registerSpan(config_.map);
    return ok();
}

void StageSimulator::Impl::run() noexcept {
    try {
        serveLoop();
    } catch (const std::exception& e) {
        spdlog::error("stage simulator {}:{} stopped: {}", config_.address, config_.port, e.what());
    } catch (...) {
        spdlog::error("stage simulator {}:{} stopped by an unknown exception", config_.address,
                      config_.port);
    }
}

void StageSimulator::Impl::serveLoop() {
    while (!stopping_) {
        fd_set readable;
        FD_ZERO(&readable);
        FD_SET(wakeRead_, &readable);
        FD_SET(listenFd_, &readable);
        int highest = std::max(wakeRead_, listenFd_);
        std::optional<Clock::time_point> nextDue;
        for (const Client& c : clients_) {
            FD_SET(c.fd, &readable);
            highest = std::max(highest, c.fd);
            if (!c.queue.empty() && !c.queue.front().heldForNextRequest) {
                nextDue = std::min(nextDue.value_or(c.queue.front().due), c.queue.front().due);
            }
        }
        timeval wait{};
        timeval* waitPtr = nullptr;
        if (nextDue) {
            const auto left = std::max(Clock::duration::zero(), *nextDue - Clock::now());
            const auto us = std::chrono::duration_cast<std::chrono::microseconds>(left).count();
            wait.tv_sec = static_cast<time_t>(us / 1000000);
            wait.tv_usec = static_cast<suseconds_t>(us % 1000000);
            waitPtr = &wait;
        }
        const int ready = select(highest + 1, &readable, nullptr, nullptr, waitPtr);
        if (ready < 0) {
            if (errno == EINTR) continue;
            throw std::runtime_error(std::string("select: ") + std::strerror(errno));
        }
        if (stopping_) return;
        if (FD_ISSET(listenFd_, &readable)) acceptClient();
        // Backwards, so that dropping a client does not skip the next one.
        for (std::size_t i = clients_.size(); i-- > 0;) {
            if (FD_ISSET(clients_[i].fd, &readable) && !receiveFrom(clients_[i])) drop(i);
        }
        sendDue(Clock::now());
    }
}

void StageSimulator::Impl::acceptClient() {
    const int fd = accept4(listenFd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) return;
    if (static_cast<int>(clients_.size()) >= config_.maxClients || fd >= FD_SETSIZE) {
        ::close(fd);
        return;
    }
    // Replies are single small writes; Nagle would hold a second one back for an ACK.
    const int on = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, sizeof on);
    clients_.push_back(Client{fd, {}});
    clientCount_ = clients_.size();
}

void StageSimulator::Impl::drop(std::size_t index) {
    ::close(clients_[index].fd);
    clients_.erase(clients_.begin() + static_cast<std::ptrdiff_t>(index));
    clientCount_ = clients_.size();
}

std::vector<std::uint8_t> StageSimulator::Impl::capture(const std::function<void()>& send) {
    modbus_set_socket(context_, captureWrite_);
    send();
    std::vector<std::uint8_t> bytes;
    std::array<std::uint8_t, 512> chunk{};
    while (true) {
        const auto n = recv(captureRead_, chunk.data(), chunk.size(), MSG_DONTWAIT);
        if (n <= 0) break;
        bytes.insert(bytes.end(), chunk.begin(), chunk.begin() + n);
    }
    return bytes;
}

bool StageSimulator::Impl::receiveFrom(Client& client) {
    std::array<std::uint8_t, MODBUS_TCP_MAX_ADU_LENGTH> frame{};
    modbus_set_socket(context_, client.fd);
    const int length = modbus_receive(context_, frame.data());
    if (length < 0) return false;  // closed by the client, or not Modbus
    if (length == 0) return true;
    const auto now = Clock::now();

    // A held-back reply goes out now, in front of this request's, dressed as its answer.
    for (Outgoing& held : client.queue) {
        if (!held.heldForNextRequest) continue;
        held.heldForNextRequest = false;
        held.due = now;
        held.bytes[0] = frame[0];
        held.bytes[1] = frame[1];
    }

    const StageFaultVerdict verdict = faults_.nextRequest();
    if (verdict.fate == StageFaultKind::kDisconnect) return false;

    std::vector<std::uint8_t> reply;
    if (verdict.fate == StageFaultKind::kException) {
        reply = capture([&] {
            modbus_reply_exception(context_, frame.data(),
                                   static_cast<unsigned int>(verdict.exceptionCode));
        });
    } else {
        const RegisterRequest request = parse(frame.data(), length);
        reply = capture([&] {
            const auto refused =
                controller_.serve(request, [&](std::uint16_t* registers, int count) {
                    mapping_.tab_registers = registers;
                    mapping_.nb_registers = count;
                    modbus_reply(context_, frame.data(), length, &mapping_);
                    mapping_.tab_registers = nullptr;
                });
            if (refused) {
                modbus_reply_exception(context_, frame.data(), static_cast<unsigned int>(*refused));
            }
        });
    }
    if (verdict.fate == StageFaultKind::kNoReply || reply.size() < 2) return true;
    if (verdict.fate == StageFaultKind::kProtocolError) {
        // A complete frame whose length fits no request: one data byte where registers come in
        // pairs. The client reads exactly this much and finds it wrong.
        reply = {frame[0], frame[1], 0, 0, 0, 4, frame[6], MODBUS_FC_READ_HOLDING_REGISTERS,
                 1,        0xA5};
    }
    Outgoing out;
    out.bytes = std::move(reply);
    out.due = now + verdict.latency;
    if (!client.queue.empty()) out.due = std::max(out.due, client.queue.back().due);
    out.heldForNextRequest = verdict.fate == StageFaultKind::kStaleReply;
    client.queue.push_back(std::move(out));
    return true;
}

void StageSimulator::Impl::sendDue(Clock::time_point now) {
    for (std::size_t i = clients_.size(); i-- > 0;) {
        Client& c = clients_[i];
        bool broken = false;
        while (!c.queue.empty() && !c.queue.front().heldForNextRequest &&
               c.queue.front().due <= now) {
            const auto& bytes = c.queue.front().bytes;
            if (send(c.fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) !=
                static_cast<ssize_t>(bytes.size())) {
                broken = true;
                break;
            }
            c.queue.pop_front();
        }
        if (broken) drop(i);
    }
}

Expected<std::unique_ptr<StageSimulator>> StageSimulator::start(StageSimulatorConfig config) {
    auto impl = std::make_unique<Impl>(std::move(config));
    CUP_TRY(impl->listen());
    Impl* raw = impl.get();
    impl->thread_ = std::thread([raw] { raw->run(); });
    spdlog::info("stage simulator listening on {}:{}", raw->config_.address, raw->config_.port);
    return std::unique_ptr<StageSimulator>(new StageSimulator(std::move(impl)));
}

StageSimulator::StageSimulator(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StageSimulator::~StageSimulator() = default;

const std::string& StageSimulator::address() const { return impl_->config_.address; }
int StageSimulator::port() const { return impl_->config_.port; }
double StageSimulator::positionUm() const { return impl_->controller_.positionUm(); }
StageSimulatorTruth StageSimulator::truth() const { return impl_->controller_.truth(); }
std::size_t StageSimulator::connectedClients() const { return impl_->clientCount_; }
StageFaults& StageSimulator::faults() { return impl_->faults_; }
void StageSimulator::powerCycle() { impl_->controller_.powerCycle(); }
void StageSimulator::raiseAxisError(std::uint16_t code) { impl_->controller_.raiseAxisError(code); }

}  // namespace cup::sim

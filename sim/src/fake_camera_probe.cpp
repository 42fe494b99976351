#include "fake_camera_probe.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <optional>
#include <vector>

#include "protocol/gvcp_manual.h"

namespace cup::sim {
namespace {

void put16(std::vector<std::uint8_t>& out, std::uint16_t value) {
    out.push_back(static_cast<std::uint8_t>(value >> 8));
    out.push_back(static_cast<std::uint8_t>(value));
}

std::uint16_t get16(const std::uint8_t* at) {
    return static_cast<std::uint16_t>((at[0] << 8) | at[1]);
}

// One READMEM of `count` bytes from `address`, unicast; nullopt when nothing fitting answers.
std::optional<std::string> readMemory(const std::string& host, std::uint32_t address,
                                      std::uint16_t count, std::chrono::milliseconds timeout) {
    sockaddr_in camera{};
    camera.sin_family = AF_INET;
    camera.sin_port = htons(gvcp::kControlPort);
    if (::inet_pton(AF_INET, host.c_str(), &camera.sin_addr) != 1) return std::nullopt;
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return std::nullopt;
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};

    const std::uint16_t requestId = static_cast<std::uint16_t>(0x5300 | (::getpid() & 0xFF));
    std::vector<std::uint8_t> request = {gvcp::kKey, gvcp::kFlagAckWanted};
    put16(request, gvcp::kReadMemoryCommand);
    put16(request, 8);  // address, reserved, count
    put16(request, requestId);
    put16(request, static_cast<std::uint16_t>(address >> 16));
    put16(request, static_cast<std::uint16_t>(address));
    put16(request, 0);
    put16(request, count);
    // UDP: the request is sent again every 50 ms until an answer comes (a camera still
    // starting misses the first).
    constexpr std::chrono::milliseconds kResendEvery{50};
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::array<std::uint8_t, 1024> reply{};
    auto resendAt = std::chrono::steady_clock::now();
    while (true) {
        const auto now = std::chrono::steady_clock::now();
        if (now >= deadline) return std::nullopt;
        if (now >= resendAt) {
            ::sendto(fd, request.data(), request.size(), 0,
                     reinterpret_cast<const sockaddr*>(&camera), sizeof camera);
            resendAt = now + kResendEvery;
        }
        const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(
            std::min(deadline, resendAt) - now);
        pollfd waiting{fd, POLLIN, 0};
        if (::poll(&waiting, 1, static_cast<int>(std::max<std::int64_t>(wait.count(), 1))) <= 0) {
            continue;
        }
        const ssize_t got = ::recv(fd, reply.data(), reply.size(), 0);
        if (got < static_cast<ssize_t>(gvcp::kHeaderBytes + 4 + count)) continue;
        if (get16(reply.data()) != gvcp::kStatusSuccess ||
            get16(reply.data() + 2) != gvcp::kReadMemoryAck ||
            get16(reply.data() + 6) != requestId) {
            continue;  // another request's answer, or a refusal: wait out the deadline
        }
        const auto* data = reinterpret_cast<const char*>(reply.data() + gvcp::kHeaderBytes + 4);
        return std::string(data, count);
    }
}

}  // namespace

Status probeGvcpDeviceId(const std::string& address, const std::string& serial,
                         std::chrono::milliseconds timeout) {
    auto id = readMemory(address, gvcp::kSerialNumberRegister, gvcp::kSerialNumberBytes, timeout);
    auto unavailable = [&](const std::string& why) {
        Error e{ErrorCode::kDeviceUnavailable,
                "simulated camera on " + address + ":3956: " + why +
                    " (the address must be one an interface has: lo has only 127.0.0.1 unless "
                    "a test's own network namespace adds 127.0.0.N; or another camera holds "
                    "the port)",
                {}};
        e.data["address"] = address;
        return e;
    };
    if (!id) return fail(unavailable("GVCP does not answer"));
    const std::string answered(id->c_str(), strnlen(id->c_str(), id->size()));
    if (answered != serial) {
        return fail(unavailable("GVCP is answered by camera '" + answered + "', not by this one ('" +
                                serial + "')"));
    }
    return ok();
}

}  // namespace cup::sim

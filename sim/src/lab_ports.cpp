#include "lab_ports.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace cup::sim {

Status checkGvcpPortFree(const std::string& address) {
    const std::string where = address + ":" + std::to_string(kGvcpPort);
    auto unavailable = [&](const std::string& why) {
        Error e{ErrorCode::kDeviceUnavailable, "simulated camera: " + why, {}};
        e.data["address"] = address;
        e.data["port"] = static_cast<std::int64_t>(kGvcpPort);
        return fail(std::move(e));
    };
    sockaddr_in at{};
    at.sin_family = AF_INET;
    at.sin_port = htons(static_cast<std::uint16_t>(kGvcpPort));
    if (::inet_pton(AF_INET, address.c_str(), &at.sin_addr) != 1) {
        return Error::invalidParams("camera.address", "an IPv4 address", address);
    }
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        return unavailable("cannot check " + where + ": no socket: " + std::strerror(errno));
    }
    // No SO_REUSEADDR: the bind must fail if anyone holds the port, with or without it.
    const int bound = ::bind(fd, reinterpret_cast<const sockaddr*>(&at), sizeof at);
    const int error = errno;
    ::close(fd);
    if (bound == 0) return ok();
    if (error == EADDRINUSE) {
        return unavailable("GVCP port " + where +
                           " is already in use (another cupd-sim or simulated "
                           "camera?)");
    }
    if (error == EADDRNOTAVAIL) {
        return unavailable("cannot bind " + where + ": no network interface has the address " +
                           address +
                           " (lo has only 127.0.0.1 unless a network namespace adds 127.0.0.N: "
                           "tests/support/netns_run.sh)");
    }
    return unavailable("cannot bind " + where + ": " + std::strerror(error));
}

}  // namespace cup::sim

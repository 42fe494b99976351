#pragma once
// The socket side: TCP and Unix listeners on one asio io_context and thread; one connection
// per client with its framer, its session and a bounded outgoing queue. Requests are
// dispatched on the io thread (quick calls answer at once; slow ones defer to the job runner).
// start/stop from the owning thread; everything else runs on the io thread.

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include <cup/core/expected.h>
#include <cup/daemon/access.h>
#include <cup/daemon/dispatcher.h>
#include <cup/daemon/event_bus.h>
#include <cup/proto/method_table.h>

namespace cup::daemon {

struct ServerOptions {
    std::string tcpHost = "127.0.0.1";
    std::uint16_t tcpPort = 7287;  // 0: pick a free port (tests)
    bool tcpEnabled = true;
    std::string unixPath;          // empty: no Unix socket
    std::size_t lineLimit = 16u * 1024u * 1024u;
    std::size_t eventQueue = 1024;            // events buffered per subscriber
    std::size_t outgoingLimit = 64u << 20;    // bytes queued to a client that does not read
    std::size_t socketSendBuffer = 0;         // SO_SNDBUF of TCP clients; 0: the kernel's autotuning
    std::size_t maxBatch = 100;               // elements of one JSON-RPC batch (limits.max_batch)
    NetworkList trusted;                      // TCP peers that are operators without login
    proto::Role unixRole = proto::Role::kOperator;  // every Unix-socket peer's role
    // Connections beyond this many (TCP and Unix together) get one error line and are closed.
    std::size_t maxConnections = 64;
    // A line begun but not ended within this long closes its connection, whoever sent it.
    std::chrono::milliseconds lineTimeout{30000};
    // An observer that sends no request for this long is closed; 0: never.
    std::chrono::milliseconds idleTimeout{300000};
};

class Server {
public:
    Server(ServerOptions options, const DaemonMethods& methods, AdvisoryLock& lock,
           EventBus& bus);
    ~Server();
    Server(const Server&) = delete;
    Server& operator=(const Server&) = delete;

    // Binds the listeners (an address in use is an error naming it) and starts the io thread.
    Status start();
    void stop();
    std::uint16_t tcpPort() const;
    std::size_t connectionCount() const;

    // Sends the session its queued events (called by a subscription's wake-up).
    void flushEvents(const std::shared_ptr<Session>& session);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace cup::daemon

#include <cup/daemon/server.h>

#include <atomic>
#include <deque>
#include <filesystem>
#include <mutex>
#include <set>
#include <vector>

#include <asio.hpp>
#include <spdlog/spdlog.h>

#include <cup/proto/framing.h>
#include <cup/proto/jsonrpc.h>

#include "net/accept_backoff.h"
#include "net/unix_listener.h"

namespace cup::daemon {

namespace {

using Socket = asio::generic::stream_protocol::socket;

class Connection : public std::enable_shared_from_this<Connection> {
public:
    Connection(Socket socket, std::shared_ptr<Session> session, const ServerOptions& options,
               Dispatcher& dispatcher, EventBus& bus, AdvisoryLock& lock,
               std::function<void(Connection*)> onClosed)
        : socket_(std::move(socket)),
          session_(std::move(session)),
          options_(options),
          dispatcher_(dispatcher),
          bus_(bus),
          lock_(lock),
          framer_(options.lineLimit),
          onClosed_(std::move(onClosed)),
          lineTimer_(socket_.get_executor()),
          idleTimer_(socket_.get_executor()) {}

    void start() {
        std::weak_ptr<Connection> weak = weak_from_this();
        auto executor = socket_.get_executor();
        // dispatch, not post: an answer given on the io thread is queued at once, so it is ahead
        // of anything that thread does next (such as closing for shutdown).
        session_->send = [weak, executor](std::string line) {
            asio::dispatch(executor, [weak, line = std::move(line)]() mutable {
                if (auto self = weak.lock()) self->queue(std::move(line));
            });
        };
        watchIdle();
        readMore();
    }

    void close() {
        if (closed_) return;
        closed_ = true;
        asio::error_code ignored;
        socket_.shutdown(asio::socket_base::shutdown_both, ignored);
        socket_.close(ignored);
        lineTimer_.cancel();
        idleTimer_.cancel();
        if (session_->subscription) bus_.unsubscribe(session_->subscription);
        lock_.sessionClosed(session_->id);
        // session_->send stays as it is: a job thread may be calling it right now (a deferred
        // reply), and what it posts finds the connection gone (weak) or closed (queue()).
        onClosed_(this);
    }

    void flushEvents() {
        if (closed_ || !session_->subscription) return;
        // While the socket is still taking the last write, events wait in the subscription's
        // bounded queue: a client that stops reading fills that queue (and is told what it
        // lost), never the daemon's memory, and never slows anyone else.
        if (writing_) return;
        for (auto& event : session_->subscription->drain()) {
            Json params = {{"topic", event.topic}, {"seq", event.seq}, {"time", event.time},
                           {"data", std::move(event.data)}};
            queue(proto::toText(proto::makeNotification("event", std::move(params))));
        }
    }

    std::shared_ptr<Session> session() const { return session_; }

    // Stops reading; closes once what is queued (e.g. the answer to system.shutdown) is sent.
    void closeWhenFlushed() {
        if (closed_) return;
        asio::error_code ignored;
        socket_.shutdown(asio::socket_base::shutdown_receive, ignored);
        closeAfterWrite_ = true;
        if (!writing_) close();
    }

private:
    void readMore() {
        auto self = shared_from_this();
        socket_.async_read_some(asio::buffer(readBuffer_),
                                [self](const asio::error_code& ec, std::size_t n) {
                                    self->onRead(ec, n);
                                });
    }

    void onRead(const asio::error_code& ec, std::size_t n) {
        if (closed_ || closeAfterWrite_) return;  // closing: what comes now is not read
        if (ec) {
            close();
            return;
        }
        if (!framer_.feed(std::string_view(readBuffer_.data(), n))) {
            rejectOversize();
            return;
        }
        bool lineEnded = false;
        while (auto line = framer_.nextLine()) {
            lineEnded = true;
            if (line->find_first_not_of(" \t") == std::string::npos) continue;
            watchIdle();
            handleGuarded(*line);
            if (closed_) return;
        }
        if (framer_.overflowed()) {
            rejectOversize();
            return;
        }
        watchPartialLine(lineEnded);
        readMore();
    }

    // A line begun must end within limits.line_timeout_ms, whoever sends it. The clock starts
    // with the line's first byte, so a client trickling a byte at a time gains nothing.
    void watchPartialLine(bool lineEnded) {
        if (framer_.buffered() == 0) {
            lineTimerArmed_ = false;
            lineTimer_.cancel();
            return;
        }
        if (lineTimerArmed_ && !lineEnded) return;  // the same line goes on
        lineTimerArmed_ = true;
        lineTimer_.expires_after(options_.lineTimeout);
        lineTimer_.async_wait([weak = weak_from_this()](const asio::error_code& ec) {
            auto self = weak.lock();
            // A wait that completed just before being re-armed or cancelled is stale.
            if (ec || !self || !self->lineTimerArmed_ ||
                std::chrono::steady_clock::now() < self->lineTimer_.expiry()) {
                return;
            }
            self->closeForTimeout("request line not finished", "limits.line_timeout_ms",
                                  self->options_.lineTimeout);
        });
    }

    // An observer (a peer that is not trusted and has not logged in) that sends no request for
    // limits.idle_timeout_ms gives its slot back; operators and admins are never idle-closed.
    void watchIdle() {
        if (options_.idleTimeout.count() == 0 || session_->role.load() != proto::Role::kObserver) {
            idleTimer_.cancel();
            return;
        }
        idleTimer_.expires_after(options_.idleTimeout);
        idleTimer_.async_wait([weak = weak_from_this()](const asio::error_code& ec) {
            auto self = weak.lock();
            if (ec || !self || self->session_->role.load() != proto::Role::kObserver ||
                std::chrono::steady_clock::now() < self->idleTimer_.expiry()) {
                return;
            }
            self->closeForTimeout("no request from this observer (auth.login to stay longer)",
                                  "limits.idle_timeout_ms", self->options_.idleTimeout);
        });
    }

    void closeForTimeout(const std::string& what, const char* key,
                         std::chrono::milliseconds limit) {
        if (closed_ || closeAfterWrite_) return;
        spdlog::info("{}: {} within {} ms ({}); closing the connection", session_->peer, what,
                     limit.count(), key);
        // A client whose last answer is still being written may not be reading at all: telling
        // it why could wait forever.
        if (writing_) {
            close();
            return;
        }
        Error e{ErrorCode::kTimeout,
                what + " within " + std::to_string(limit.count()) + " ms (" + key +
                    "); the connection is closed",
                {}};
        e.data["limit"] = std::string(key);
        e.data["limit_ms"] = static_cast<std::int64_t>(limit.count());
        queue(proto::toText(proto::makeError(nullptr, e)));
        closeAfterWrite_ = true;
        if (!writing_) close();
    }

    // The dispatcher answers through Expected, but a bug below it (a throwing accessor, an
    // allocation) must cost this request only: it gets −32603 and the connection reads on.
    void handleGuarded(const std::string& line) {
        try {
            dispatcher_.handleLine(line, session_);
        } catch (const std::exception& e) {
            answerInternalError(e.what());
        } catch (...) {
            answerInternalError("a non-standard exception");
        }
    }

    void answerInternalError(const std::string& what) {
        spdlog::error("{}: a request failed inside the daemon: {}", session_->peer, what);
        try {
            queue(proto::toText(proto::makeError(
                nullptr, Error::internal("the request failed inside the daemon (" + what +
                                         "); the daemon is still running; report this with "
                                         "its log"))));
        } catch (...) {
            close();  // not even an answer could be built: this connection alone ends
        }
    }

    void rejectOversize() {
        spdlog::warn("{}: request line over {} bytes; closing the connection", session_->peer,
                     options_.lineLimit);
        Error e{ErrorCode::kInvalidRequest,
                "request line longer than " + std::to_string(options_.lineLimit) +
                    " bytes; the connection is closed",
                {}};
        e.data["limit_bytes"] = static_cast<std::int64_t>(options_.lineLimit);
        queue(proto::toText(proto::makeError(nullptr, e)));
        closeAfterWrite_ = true;
        if (!writing_) close();
    }

    void queue(std::string line) {
        if (closed_) return;
        queuedBytes_ += line.size() + 1;
        if (queuedBytes_ > options_.outgoingLimit) {
            spdlog::warn("{}: {} bytes waiting to be read; closing the connection",
                         session_->peer, queuedBytes_);
            close();
            return;
        }
        line.push_back('\n');
        outbox_.push_back(std::move(line));
        if (!writing_) writeNext();
    }

    void writeNext() {
        if (outbox_.empty()) {
            writing_ = false;
            if (closeAfterWrite_) {
                close();
                return;
            }
            flushEvents();  // what waited while the socket was busy
            return;
        }
        writing_ = true;
        auto self = shared_from_this();
        asio::async_write(socket_, asio::buffer(outbox_.front()),
                          [self](const asio::error_code& ec, std::size_t) {
                              if (self->closed_) return;
                              if (ec) {
                                  self->close();
                                  return;
                              }
                              self->queuedBytes_ -= self->outbox_.front().size();
                              self->outbox_.pop_front();
                              self->writeNext();
                          });
    }

    Socket socket_;
    std::shared_ptr<Session> session_;
    const ServerOptions& options_;
    Dispatcher& dispatcher_;
    EventBus& bus_;
    AdvisoryLock& lock_;
    proto::LineFramer framer_;
    std::function<void(Connection*)> onClosed_;
    std::array<char, 65536> readBuffer_{};
    std::deque<std::string> outbox_;
    std::size_t queuedBytes_ = 0;
    bool writing_ = false;
    bool closed_ = false;
    bool closeAfterWrite_ = false;
    asio::steady_timer lineTimer_;
    asio::steady_timer idleTimer_;
    bool lineTimerArmed_ = false;
};

}  // namespace

struct Server::Impl {
    Impl(ServerOptions o, const DaemonMethods& methods, AdvisoryLock& l, EventBus& b)
        : options(std::move(o)),
          dispatcher(methods, l, {options.maxBatch, options.outgoingLimit}),
          lock(l),
          bus(b) {}

    ServerOptions options;
    Dispatcher dispatcher;
    AdvisoryLock& lock;
    EventBus& bus;
    asio::io_context io;
    std::optional<asio::ip::tcp::acceptor> tcp;
    std::optional<asio::local::stream_protocol::acceptor> unixAcceptor;
    net::AcceptBackoff tcpBackoff{io, "TCP listener"};
    net::AcceptBackoff unixBackoff{io, "Unix socket listener"};
    std::optional<net::UnixSocketFile> unixFile;
    bool refusing = false;  // at limits.max_connections (io thread only)
    std::thread thread;
    std::atomic<std::uint64_t> nextSessionId{1};
    std::map<Connection*, std::shared_ptr<Connection>> connections;  // io thread only
    std::atomic<std::size_t> connectionCount{0};
    std::uint16_t boundPort = 0;
    bool stopping = false;  // io thread only

    void adopt(Socket socket, std::string peer, std::string peerAddress, bool viaUnix,
               proto::Role role) {
        auto session = std::make_shared<Session>();
        session->id = nextSessionId++;
        session->peer = std::move(peer);
        session->peerAddress = std::move(peerAddress);
        session->viaUnixSocket = viaUnix;
        session->role = role;
        auto connection = std::make_shared<Connection>(
            std::move(socket), session, options, dispatcher, bus, lock,
            [this](Connection* c) {
                connections.erase(c);
                connectionCount = connections.size();
                refusing = refusing && connections.size() >= options.maxConnections;
                tcpBackoff.wake();  // a descriptor is free again
                unixBackoff.wake();
                if (stopping && connections.empty()) io.stop();
            });
        connections[connection.get()] = connection;
        connectionCount = connections.size();
        spdlog::debug("session {} from {} as {}", session->id, session->peer,
                      proto::toString(role));
        connection->start();
    }

    // After a failed accept: a client that gave up is skipped at once; anything else (out of
    // descriptors above all) pauses this listener instead of spinning on it.
    void acceptFailed(const asio::error_code& ec, net::AcceptBackoff& backoff,
                      std::function<void()> again) {
        if (ec == asio::error::operation_aborted) return;
        if (ec == asio::error::connection_aborted) {
            again();
            return;
        }
        backoff.pause(ec, std::move(again));
    }

    // Past limits.max_connections a client is told why in one line, then closed.
    template <typename StreamSocket>
    bool refuseOverLimit(StreamSocket& socket, const std::string& peer) {
        if (connections.size() < options.maxConnections) return false;
        const auto limit = static_cast<double>(options.maxConnections);
        if (!refusing) {
            spdlog::warn("{} connections open (limits.max_connections); refusing {} and any "
                         "more until one closes",
                         connections.size(), peer);
            refusing = true;
        }
        const Error e = Error::limitExceeded(
            "limits.max_connections", limit, limit + 1,
            "cupd already serves " + std::to_string(options.maxConnections) +
                " connections (limits.max_connections); try again later");
        const std::string line = proto::toText(proto::makeError(nullptr, e)) + "\n";
        asio::error_code ignored;
        // A fresh socket's send buffer takes one line at once; never wait on this client.
        socket.non_blocking(true, ignored);
        asio::write(socket, asio::buffer(line), ignored);
        socket.shutdown(asio::socket_base::shutdown_both, ignored);
        socket.close(ignored);
        return true;
    }

    void acceptTcp() {
        tcp->async_accept([this](const asio::error_code& ec, asio::ip::tcp::socket socket) {
            if (ec) {
                acceptFailed(ec, tcpBackoff, [this] { acceptTcp(); });
                return;
            }
            tcpBackoff.accepted();
            asio::error_code endpointError;
            const auto remote = socket.remote_endpoint(endpointError);
            const std::string address = endpointError ? "?" : remote.address().to_string();
            const std::string peer = address + ":" + std::to_string(endpointError ? 0 : remote.port());
            const bool trusted = !endpointError && options.trusted.contains(remote.address());
            if (refuseOverLimit(socket, peer)) {
                acceptTcp();
                return;
            }
            if (options.socketSendBuffer > 0) {
                // A fixed kernel buffer: a client that stops reading is noticed after this much
                // (its events then wait in its bounded queue) instead of after megabytes.
                asio::error_code ignored;
                socket.set_option(asio::socket_base::send_buffer_size(
                                      static_cast<int>(options.socketSendBuffer)),
                                  ignored);
            }
            adopt(Socket(std::move(socket)), peer, address, false,
                  trusted ? proto::Role::kOperator : proto::Role::kObserver);
            acceptTcp();
        });
    }

    void acceptUnix() {
        unixAcceptor->async_accept(
            [this](const asio::error_code& ec, asio::local::stream_protocol::socket socket) {
                if (ec) {
                    acceptFailed(ec, unixBackoff, [this] { acceptUnix(); });
                    return;
                }
                unixBackoff.accepted();
                if (refuseOverLimit(socket, "unix")) {
                    acceptUnix();
                    return;
                }
                // The socket file (0600) decides who may connect: its owner, with the role the
                // config gives (access.unix_role: operator, or admin for system.shutdown).
                adopt(Socket(std::move(socket)), "unix", "unix", true, options.unixRole);
                acceptUnix();
            });
    }
};

Server::Server(ServerOptions options, const DaemonMethods& methods, AdvisoryLock& lock,
               EventBus& bus)
    : impl_(std::make_unique<Impl>(std::move(options), methods, lock, bus)) {}

Server::~Server() { stop(); }

Status Server::start() {
    auto& o = impl_->options;
    std::string binding;  // what is being bound, for the error message
    try {
        if (o.tcpEnabled) {
            binding = o.tcpHost + ":" + std::to_string(o.tcpPort);
            const auto address = asio::ip::make_address(o.tcpHost);
            asio::ip::tcp::endpoint endpoint(address, o.tcpPort);
            impl_->tcp.emplace(impl_->io);
            impl_->tcp->open(endpoint.protocol());
            impl_->tcp->set_option(asio::socket_base::reuse_address(true));
            impl_->tcp->bind(endpoint);
            impl_->tcp->listen();
            impl_->boundPort = impl_->tcp->local_endpoint().port();
            impl_->acceptTcp();
        }
        if (!o.unixPath.empty()) {
            binding = o.unixPath;
            impl_->unixAcceptor.emplace(impl_->io);
            auto bound = net::bindUnixListener(*impl_->unixAcceptor, o.unixPath);
            if (!bound) return fail(std::move(bound).error());
            impl_->unixFile = std::move(*bound);
            impl_->acceptUnix();
        }
    } catch (const std::system_error& e) {
        Error err{ErrorCode::kInvalidParams,
                  "cannot listen on " + binding + ": " + e.what() +
                      (e.code() == asio::error::address_in_use
                           ? " (another cupd may be running there; choose another --listen)"
                           : ""),
                  {}};
        err.data["address"] = binding;
        return err;
    }
    impl_->thread = std::thread([this] {
        // A handler that throws unwinds out of run(); the loop goes on with the next handler
        // (asio keeps the context running), so one bad request cannot stop every connection.
        while (true) {
            try {
                impl_->io.run();
                return;
            } catch (const std::exception& e) {
                spdlog::error("io thread: a handler threw: {}; serving on", e.what());
            } catch (...) {
                spdlog::error("io thread: a handler threw a non-standard exception; serving on");
            }
        }
    });
    return ok();
}

void Server::stop() {
    if (!impl_->thread.joinable()) return;
    // Answers already queued still go out (bounded by a grace period), then the loop ends.
    asio::steady_timer grace(impl_->io, std::chrono::milliseconds(500));
    asio::post(impl_->io, [this, &grace] {
        asio::error_code ignored;
        if (impl_->tcp) impl_->tcp->close(ignored);
        if (impl_->unixAcceptor) impl_->unixAcceptor->close(ignored);
        impl_->tcpBackoff.cancel();
        impl_->unixBackoff.cancel();
        auto connections = impl_->connections;
        for (auto& [raw, connection] : connections) connection->closeWhenFlushed();
        impl_->stopping = true;
        if (impl_->connections.empty()) impl_->io.stop();
        grace.async_wait([this](const asio::error_code&) { impl_->io.stop(); });
    });
    impl_->thread.join();
    if (impl_->unixFile) net::removeUnixSocket(*impl_->unixFile);
}

std::uint16_t Server::tcpPort() const { return impl_->boundPort; }
std::size_t Server::connectionCount() const { return impl_->connectionCount.load(); }

void Server::flushEvents(const std::shared_ptr<Session>& session) {
    std::weak_ptr<Session> weak = session;
    asio::post(impl_->io, [this, weak] {
        auto s = weak.lock();
        if (!s) return;
        // Collected first: flushing may close a connection (its outbox over the limit), which
        // erases it from the map being walked.
        std::vector<std::shared_ptr<Connection>> targets;
        for (auto& [raw, connection] : impl_->connections) {
            if (connection->session() == s) targets.push_back(connection);
        }
        for (auto& connection : targets) connection->flushEvents();
    });
}

}  // namespace cup::daemon

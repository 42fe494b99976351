#include <cup/daemon/server.h>

#include <atomic>
#include <deque>
#include <filesystem>
#include <mutex>
#include <set>

#include <asio.hpp>
#include <spdlog/spdlog.h>

#include <cup/proto/framing.h>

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
          onClosed_(std::move(onClosed)) {}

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
        readMore();
    }

    void close() {
        if (closed_) return;
        closed_ = true;
        asio::error_code ignored;
        socket_.shutdown(asio::socket_base::shutdown_both, ignored);
        socket_.close(ignored);
        if (session_->subscription) bus_.unsubscribe(session_->subscription);
        lock_.sessionClosed(session_->id);
        session_->send = [](std::string) {};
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
            queue(proto::makeNotification("event", std::move(params)).dump());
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
        if (closed_) return;
        if (ec) {
            close();
            return;
        }
        if (!framer_.feed(std::string_view(readBuffer_.data(), n))) {
            rejectOversize();
            return;
        }
        while (auto line = framer_.nextLine()) {
            if (line->find_first_not_of(" \t") == std::string::npos) continue;
            dispatcher_.handleLine(*line, session_);
            if (closed_) return;
        }
        if (framer_.overflowed()) {
            rejectOversize();
            return;
        }
        readMore();
    }

    void rejectOversize() {
        spdlog::warn("{}: request line over {} bytes; closing the connection", session_->peer,
                     options_.lineLimit);
        Error e{ErrorCode::kInvalidRequest,
                "request line longer than " + std::to_string(options_.lineLimit) +
                    " bytes; the connection is closed",
                {}};
        e.data["limit_bytes"] = static_cast<std::int64_t>(options_.lineLimit);
        queue(proto::makeError(nullptr, e).dump());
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
};

}  // namespace

struct Server::Impl {
    Impl(ServerOptions o, const DaemonMethods& methods, AdvisoryLock& l, EventBus& b)
        : options(std::move(o)), dispatcher(methods, l), lock(l), bus(b) {}

    ServerOptions options;
    Dispatcher dispatcher;
    AdvisoryLock& lock;
    EventBus& bus;
    asio::io_context io;
    std::optional<asio::ip::tcp::acceptor> tcp;
    std::optional<asio::local::stream_protocol::acceptor> unixAcceptor;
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
                if (stopping && connections.empty()) io.stop();
            });
        connections[connection.get()] = connection;
        connectionCount = connections.size();
        spdlog::debug("session {} from {} as {}", session->id, session->peer,
                      proto::toString(role));
        connection->start();
    }

    void acceptTcp() {
        tcp->async_accept([this](const asio::error_code& ec, asio::ip::tcp::socket socket) {
            if (ec) {
                if (ec != asio::error::operation_aborted) acceptTcp();
                return;
            }
            asio::error_code endpointError;
            const auto remote = socket.remote_endpoint(endpointError);
            const std::string address = endpointError ? "?" : remote.address().to_string();
            const std::string peer = address + ":" + std::to_string(endpointError ? 0 : remote.port());
            const bool trusted = !endpointError && options.trusted.contains(remote.address());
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
                    if (ec != asio::error::operation_aborted) acceptUnix();
                    return;
                }
                // The socket file's permissions decide who may connect: such a peer is a local
                // user trusted with the whole daemon, so admin (system.shutdown, force_release).
                adopt(Socket(std::move(socket)), "unix", "unix", true, proto::Role::kAdmin);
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
            std::error_code ignored;
            std::filesystem::remove(o.unixPath, ignored);  // a stale socket from a crash
            impl_->unixAcceptor.emplace(impl_->io,
                                        asio::local::stream_protocol::endpoint(o.unixPath));
            // Whoever can open the socket is admin: only its owner may.
            std::filesystem::permissions(o.unixPath, std::filesystem::perms::owner_read |
                                                         std::filesystem::perms::owner_write);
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
        try {
            impl_->io.run();
        } catch (const std::exception& e) {
            spdlog::critical("io thread stopped: {}", e.what());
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
        auto connections = impl_->connections;
        for (auto& [raw, connection] : connections) connection->closeWhenFlushed();
        impl_->stopping = true;
        if (impl_->connections.empty()) impl_->io.stop();
        grace.async_wait([this](const asio::error_code&) { impl_->io.stop(); });
    });
    impl_->thread.join();
    if (!impl_->options.unixPath.empty()) {
        std::error_code ignored;
        std::filesystem::remove(impl_->options.unixPath, ignored);
    }
}

std::uint16_t Server::tcpPort() const { return impl_->boundPort; }
std::size_t Server::connectionCount() const { return impl_->connectionCount.load(); }

void Server::flushEvents(const std::shared_ptr<Session>& session) {
    std::weak_ptr<Session> weak = session;
    asio::post(impl_->io, [this, weak] {
        auto s = weak.lock();
        if (!s) return;
        for (auto& [raw, connection] : impl_->connections) {
            if (connection->session() == s) connection->flushEvents();
        }
    });
}

}  // namespace cup::daemon

#pragma once
// From one request line to its response lines: JSON-RPC parsing, batches and notifications,
// method lookup, role and lock checks, parameter validation against the method table, and
// deferred replies for calls that finish on another thread (shots, sweeps).
// Thread-safe: handleLine may run on the io thread while deferred replies arrive from others.

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <cup/daemon/session.h>
#include <cup/proto/jsonrpc.h>
#include <cup/proto/method_table.h>

namespace cup::daemon {

using Json = nlohmann::json;
using Reply = std::function<void(Expected<Json>)>;

struct CallContext {
    std::shared_ptr<Session> session;
    const proto::Request* request = nullptr;
    // A slow method calls defer(), hands the Reply to whoever finishes the work, and returns
    // any value (it is ignored). The reply may be called from any thread, exactly once.
    Reply defer();
    bool deferred = false;
    Reply deferredReply;
};

using DaemonMethods = proto::MethodTable<CallContext>;

// The advisory bench lock (lock.*): while one session holds it, operator calls from other
// sessions get −32050.
class AdvisoryLock {
public:
    struct Holder {
        std::uint64_t session = 0;
        std::string owner;
        std::string since;
    };
    std::optional<Holder> holder() const;
    // True when acquired (or already held by this session).
    bool acquire(std::uint64_t session, const std::string& owner);
    bool release(std::uint64_t session);  // false when held by another session
    void forceRelease();
    void sessionClosed(std::uint64_t session);
    bool blocks(std::uint64_t session) const;

private:
    mutable std::mutex mutex_;
    std::optional<Holder> holder_;
};

// What one line may ask for, whoever sends it (an observer that never logs in included).
struct DispatchLimits {
    std::size_t maxBatch = 100;  // elements of one batch; more: −32600 for the whole batch
    // A batch's replies are one line: while they are built they count against the bytes a
    // connection may have waiting, so a batch of large answers cannot grow without bound.
    std::size_t maxBatchReplyBytes = 64u << 20;
};

class Dispatcher {
public:
    Dispatcher(const DaemonMethods& methods, AdvisoryLock& lock, DispatchLimits limits = {})
        : methods_(methods), lock_(lock), limits_(limits) {}

    // Answers through session->send: one line per response (a batch's responses as one array).
    void handleLine(const std::string& line, const std::shared_ptr<Session>& session);

private:
    // Runs one call; `done` receives its response (nullopt for a notification).
    void runCall(const proto::Request& request, const std::shared_ptr<Session>& session,
                 std::function<void(std::optional<Json>)> done);

    const DaemonMethods& methods_;
    AdvisoryLock& lock_;
    DispatchLimits limits_;
};

}  // namespace cup::daemon

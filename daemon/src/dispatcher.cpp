#include <cup/daemon/dispatcher.h>

#include <atomic>

#include <spdlog/spdlog.h>

namespace cup::daemon {

Reply CallContext::defer() {
    deferred = true;
    return deferredReply;
}

std::optional<AdvisoryLock::Holder> AdvisoryLock::holder() const {
    std::lock_guard lock(mutex_);
    return holder_;
}

bool AdvisoryLock::acquire(std::uint64_t session, const std::string& owner) {
    std::lock_guard lock(mutex_);
    if (holder_ && holder_->session != session) return false;
    holder_ = Holder{session, owner, isoTimeNow()};
    return true;
}

bool AdvisoryLock::release(std::uint64_t session) {
    std::lock_guard lock(mutex_);
    if (holder_ && holder_->session != session) return false;
    holder_.reset();
    return true;
}

void AdvisoryLock::forceRelease() {
    std::lock_guard lock(mutex_);
    holder_.reset();
}

void AdvisoryLock::sessionClosed(std::uint64_t session) {
    std::lock_guard lock(mutex_);
    if (holder_ && holder_->session == session) holder_.reset();
}

bool AdvisoryLock::blocks(std::uint64_t session) const {
    std::lock_guard lock(mutex_);
    return holder_ && holder_->session != session;
}

namespace {

// Collects a batch's responses, some of which may arrive later from other threads. Each is
// kept as text, so that what the batch will send is counted as it grows.
struct BatchReply {
    std::mutex mutex;
    std::string texts;  // the responses so far, comma-separated
    std::size_t count = 0;
    std::size_t remaining = 0;
    std::size_t byteLimit = 0;
    bool overflowed = false;
    std::shared_ptr<Session> session;

    void add(std::optional<Json> response) {
        std::string line;
        {
            std::lock_guard lock(mutex);
            if (response && !overflowed) {
                std::string text = proto::toText(*response);
                if (texts.size() + text.size() + 2 > byteLimit) {
                    overflowed = true;  // the rest still run, their answers are dropped
                    texts.clear();
                    texts.shrink_to_fit();
                } else {
                    if (count++ != 0) texts.push_back(',');
                    texts += text;
                }
            }
            if (--remaining != 0) return;
            if (overflowed) {
                Error e = Error::limitExceeded(
                    "batch reply bytes", static_cast<double>(byteLimit), static_cast<double>(byteLimit) + 1,
                    "the batch's replies together exceed " + std::to_string(byteLimit) +
                        " bytes; every call ran, but their answers are not sent: ask for large "
                        "items in separate requests");
                line = proto::toText(proto::makeError(nullptr, e));
            } else if (count == 0) {
                return;  // notifications only
            } else {
                line = "[" + texts + "]";
            }
        }
        session->send(std::move(line));
    }
};

Error methodNotFound(const std::string& name) {
    Error e{ErrorCode::kMethodNotFound,
            "method not found: '" + name + "'; system.methods lists what this daemon offers",
            {}};
    e.data["method"] = name;
    return e;
}

}  // namespace

void Dispatcher::handleLine(const std::string& line, const std::shared_ptr<Session>& session) {
    proto::ParsedMessage message = proto::parseMessage(line);
    if (message.errorResponse) {
        session->send(proto::toText(*message.errorResponse));
        return;
    }
    if (!message.isBatch) {
        auto& call = message.calls.front();
        if (call.errorResponse) {
            session->send(proto::toText(*call.errorResponse));
            return;
        }
        runCall(*call.request, session, [session](std::optional<Json> response) {
            if (response) session->send(proto::toText(*response));
        });
        return;
    }
    if (message.calls.size() > limits_.maxBatch) {
        Error e{ErrorCode::kInvalidRequest,
                "a batch of " + std::to_string(message.calls.size()) + " requests exceeds limits.max_batch (" +
                    std::to_string(limits_.maxBatch) + "); none of them ran: send it in smaller batches",
                {}};
        e.data["limit"] = static_cast<std::int64_t>(limits_.maxBatch);
        e.data["count"] = static_cast<std::int64_t>(message.calls.size());
        session->send(proto::toText(proto::makeError(nullptr, e)));
        return;
    }
    auto batch = std::make_shared<BatchReply>();
    batch->remaining = message.calls.size();
    batch->byteLimit = limits_.maxBatchReplyBytes;
    batch->session = session;
    for (auto& call : message.calls) {
        if (call.errorResponse) {
            batch->add(std::move(call.errorResponse));
            continue;
        }
        runCall(*call.request, session,
                [batch](std::optional<Json> response) { batch->add(std::move(response)); });
    }
}

void Dispatcher::runCall(const proto::Request& request, const std::shared_ptr<Session>& session,
                         std::function<void(std::optional<Json>)> done) {
    const Json id = request.id;
    const bool notification = request.isNotification;
    auto finish = [done, id, notification](const Expected<Json>& result) {
        if (notification) {
            done(std::nullopt);
        } else if (result) {
            done(proto::makeResult(id, *result));
        } else {
            done(proto::makeError(id, result.error()));
        }
    };

    const auto* entry = methods_.find(request.method);
    if (entry == nullptr) {
        finish(methodNotFound(request.method));
        return;
    }
    const proto::Role role = session->role.load();
    if (static_cast<int>(role) < static_cast<int>(entry->spec.role)) {
        Error e{ErrorCode::kUnauthorized,
                request.method + " needs role " + proto::toString(entry->spec.role) +
                    "; this connection is " + proto::toString(role) +
                    (entry->spec.role == proto::Role::kOperator
                         ? " (log in with auth.login and the token, or connect from a trusted "
                           "network)"
                         : ""),
                {}};
        e.data["required_role"] = std::string(proto::toString(entry->spec.role));
        e.data["role"] = std::string(proto::toString(role));
        finish(e);
        return;
    }
    const bool lockExempt = request.method.rfind("lock.", 0) == 0 ||
                            request.method.rfind("auth.", 0) == 0;
    if (entry->spec.role != proto::Role::kObserver && !lockExempt && lock_.blocks(session->id)) {
        const auto holder = lock_.holder();
        Error e{ErrorCode::kLocked,
                "the bench is locked by '" + (holder ? holder->owner : std::string("?")) +
                    "' since " + (holder ? holder->since : std::string("?")) +
                    "; wait for lock.release (or an admin's lock.force_release)",
                {}};
        if (holder) e.data["owner"] = holder->owner;
        finish(e);
        return;
    }
    auto params = proto::validateParams(entry->spec, request.params);
    if (!params) {
        finish(params.error());
        return;
    }
    CallContext context;
    context.session = session;
    context.request = &request;
    auto once = std::make_shared<std::atomic<bool>>(false);
    context.deferredReply = [finish, once](Expected<Json> result) {
        if (!once->exchange(true)) finish(result);
    };
    Expected<Json> result = Json(nullptr);
    try {
        result = entry->handler(context, *params);
    } catch (const std::exception& e) {
        // Handlers report through Expected; anything thrown is a bug, not the client's fault.
        spdlog::error("{} threw: {}", request.method, e.what());
        result = Error::internal(request.method + " failed unexpectedly: " + e.what());
    }
    if (!context.deferred) context.deferredReply(std::move(result));
}

}  // namespace cup::daemon

// system.*, rpc.discover, auth.*, lock.*, events.*, model.theory: the methods that need no
// instrument.
#include <cup/core/lightspring.h>
#include <cup/core/units.h>
#include <cup/daemon/app.h>

#include <spdlog/spdlog.h>

namespace cup::daemon {

namespace s = proto::schema;
using proto::Params;
using proto::Role;

void App::registerSystemMethods() {
    methods_.add({"system.info", Role::kObserver, "Who this daemon is and where it keeps its data",
                  {}, s::object()},
                 [this](CallContext&, const Params&) -> Expected<Json> {
                     const double uptime = std::chrono::duration<double>(
                                               std::chrono::steady_clock::now() - startedAt_)
                                               .count();
                     return Json{{"name", "cupd"},
                                 {"version", kVersion},
                                 {"api_version", kApiVersion},
                                 {"uptime_s", uptime},
                                 {"config_path", config_.path},
                                 {"data_dir", config_.dataDir},
                                 {"sim", !config_.sim.is_null()}};
                 });
    methods_.add({"system.status", Role::kObserver, "What the daemon is doing now", {},
                  s::object()},
                 [this](CallContext&, const Params&) -> Expected<Json> { return statusSnapshot(); });
    methods_.add({"system.methods", Role::kObserver,
                  "Every method with its role and parameters (short form of rpc.discover)", {},
                  {{"type", "array"}}},
                 [this](CallContext&, const Params&) -> Expected<Json> {
                     return proto::methodSummaries(methods_.specs());
                 });
    methods_.add({"rpc.discover", Role::kObserver,
                  "The OpenRPC document of this daemon, generated from its method table", {},
                  s::object()},
                 [this](CallContext&, const Params&) -> Expected<Json> {
                     return proto::openRpcDocument(methods_.specs(), "cupd", kVersion);
                 });
    methods_.add({"system.shutdown", Role::kAdmin,
                  "Finish the file being written, then exit 0", {}, s::object()},
                 [this](CallContext& ctx, const Params&) -> Expected<Json> {
                     spdlog::info("shutdown requested by {}", ctx.session->peer);
                     requestShutdown();
                     return Json::object();
                 });
}

void App::registerAccessMethods() {
    methods_.add({"auth.login", Role::kObserver,
                  "Become operator with the token from the configured token file",
                  {{"token", s::string(4096), true, "the token"}}, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const std::string& peer = ctx.session->peerAddress;
                     if (const long long wait = logins_.waitMs(peer); wait > 0) {
                         Error e{ErrorCode::kUnauthorized,
                                 "too many failed logins from " + peer + "; try again in " +
                                     std::to_string((wait + 999) / 1000) + " s",
                                 {}};
                         e.data["retry_after_ms"] = static_cast<std::int64_t>(wait);
                         return e;
                     }
                     if (!token_.matches(p.value("token", std::string()))) {
                         logins_.recordFailure(peer);
                         // The token itself is never logged.
                         spdlog::warn("failed auth.login from {}", ctx.session->peer);
                         return Error{ErrorCode::kUnauthorized,
                                      token_.configured()
                                          ? "wrong token"
                                          : "logins are disabled: the daemon has no "
                                            "access.token_file",
                                      {}};
                     }
                     logins_.recordSuccess(peer);
                     if (static_cast<int>(ctx.session->role.load()) <
                         static_cast<int>(Role::kOperator)) {
                         ctx.session->role = Role::kOperator;
                     }
                     spdlog::info("{} logged in as {}", ctx.session->peer,
                                  proto::toString(ctx.session->role.load()));
                     return Json{{"role", proto::toString(ctx.session->role.load())}};
                 });

    auto lockResult = [this]() -> Json {
        const auto h = lock_.holder();
        if (!h) return {{"locked", false}, {"owner", nullptr}};
        return {{"locked", true}, {"owner", h->owner}, {"since", h->since}};
    };
    methods_.add({"lock.acquire", Role::kOperator, "Take the advisory bench lock",
                  {{"owner", s::string(), false, "who holds it (free text)"}}, s::object()},
                 [this, lockResult](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const std::string owner = p.value("owner", ctx.session->peer);
                     if (!lock_.acquire(ctx.session->id, owner)) {
                         const auto h = lock_.holder();
                         Error e{ErrorCode::kLocked,
                                 "the bench is locked by '" + (h ? h->owner : "?") + "'", {}};
                         if (h) e.data["owner"] = h->owner;
                         return e;
                     }
                     return lockResult();
                 });
    methods_.add({"lock.release", Role::kOperator, "Give the advisory bench lock back", {},
                  s::object()},
                 [this, lockResult](CallContext& ctx, const Params&) -> Expected<Json> {
                     if (!lock_.release(ctx.session->id)) {
                         return Error{ErrorCode::kLocked,
                                      "the lock is held by another client; only it (or an admin "
                                      "with lock.force_release) can release it",
                                      {}};
                     }
                     return lockResult();
                 });
    methods_.add({"lock.force_release", Role::kAdmin, "Break another client's lock", {},
                  s::object()},
                 [this, lockResult](CallContext& ctx, const Params&) -> Expected<Json> {
                     spdlog::warn("lock force-released by {}", ctx.session->peer);
                     lock_.forceRelease();
                     return lockResult();
                 });
}

void App::registerEventMethods() {
    methods_.add({"events.subscribe", Role::kObserver,
                  "Receive events of these topics ('*' for all), starting from a snapshot",
                  {{"topics", s::arrayOf(s::string(s::kMaxIdLength), 64), true, "topic names or '*'"}},
                  s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     auto& session = ctx.session;
                     std::set<std::string> topics;
                     for (const auto& t : p.at("topics")) topics.insert(t.get<std::string>());
                     if (!session->subscription) {
                         std::weak_ptr<Session> weak = session;
                         session->subscription =
                             bus_.subscribe(config_.eventQueue, [this, weak] {
                                 if (auto strong = weak.lock()) wakeSubscriber(strong);
                             });
                     }
                     auto current = session->subscription->topics();
                     current.insert(topics.begin(), topics.end());
                     if (current.size() > config_.maxSubscriptions) {
                         return Error::limitExceeded(
                             "topics", static_cast<double>(config_.maxSubscriptions),
                             static_cast<double>(current.size()),
                             "this connection would follow " + std::to_string(current.size()) +
                                 " topics; limits.max_subscriptions allows " +
                                 std::to_string(config_.maxSubscriptions) +
                                 " (subscribe to '*' for all, or unsubscribe some)");
                     }
                     session->subscription->setTopics(current);
                     return Json{{"topics", current}, {"snapshot", statusSnapshot()}};
                 });
    methods_.add({"events.unsubscribe", Role::kObserver, "Stop receiving these topics",
                  {{"topics", s::arrayOf(s::string(s::kMaxIdLength), 64), true, "topic names or '*'"}},
                  s::object()},
                 [](CallContext& ctx, const Params& p) -> Expected<Json> {
                     auto& sub = ctx.session->subscription;
                     if (!sub) return Json{{"topics", Json::array()}};
                     auto current = sub->topics();
                     for (const auto& t : p.at("topics")) {
                         if (t == "*") current.clear();
                         current.erase(t.get<std::string>());
                     }
                     sub->setTopics(current);
                     return Json{{"topics", current}};
                 });
}

void App::registerTheoryMethods() {
    methods_.add({"model.theory", Role::kObserver,
                  "Light-spring rotation from theory (eqs. 5-7)",
                  {{"l1", s::integer(-20, 20), true, "topological charge of arm 1"},
                   {"l2", s::integer(-20, 20), true, "topological charge of arm 2"},
                   {"delay_fs", s::number(-1e6, 1e6), true, "delay between the pulses"},
                   {"tau_ps", s::number(0, 1e6), false, "chirped width (default 40)"},
                   {"tau0_fs", s::number(0, 1e9), false, "transform-limited width (default 48)"},
                   {"frame_interval_ps", s::number(0, 1e6), false, "default 2"}},
                  s::object()},
                 [](CallContext&, const Params& p) -> Expected<Json> {
                     const core::LightSpringSource source{
                         p.value("l1", 1), p.value("l2", -1),
                         units::psToSeconds(p.value("tau_ps", 40.0)),
                         units::fsToSeconds(p.value("tau0_fs", 48.0))};
                     auto t = core::rotationTheory(
                         source, units::fsToSeconds(p.value("delay_fs", 0.0)),
                         units::psToSeconds(p.value("frame_interval_ps", 2.0)));
                     if (!t) return fail(std::move(t).error());
                     const double period = units::secondsToPs(t->period);
                     return Json{
                         {"chirp_rad_per_ps2", units::radPerS2ToRadPerPs2(t->chirp)},
                         {"beat_rad_per_ps", t->beat * units::kPicosecond},
                         {"omega_deg_per_ps", units::radPerSecondToDegPerPs(t->omega)},
                         {"period_ps", std::isfinite(period) ? Json(period) : Json(nullptr)},
                         {"symmetry_deg", units::radToDeg(t->symmetryAngle)},
                         {"petals", t->petals},
                         {"deg_per_frame", units::radToDeg(t->anglePerFrame)},
                         {"aliasing_warning", t->aliasingWarning},
                         {"warnings", t->warnings}};
                 });
}

}  // namespace cup::daemon

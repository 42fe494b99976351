// sweep.*: delay sweeps (API.md "sweeps"). The work runs as jobs inside the sweep manager; these
// handlers only check what the schema cannot and hand over.
#include <cup/daemon/app.h>

#include "../sweep/sweep_manager.h"

namespace cup::daemon {

namespace s = proto::schema;
using proto::Params;
using proto::Role;

void App::registerSweepMethods() {
    const std::vector<proto::ParamSpec> startParams{
        {"delays_fs", s::arrayOf(s::number(-1e7, 1e7)), false, "the delays, in order (or start_fs/stop_fs/step_fs)"},
        {"start_fs", s::number(-1e7, 1e7), false, "first delay of a range"},
        {"stop_fs", s::number(-1e7, 1e7), false, "last delay of a range (included when the steps land on it)"},
        {"step_fs", s::number(-1e7, 1e7), false, "step of a range: non-zero, towards stop_fs"},
        {"shots_per_point", s::integer(1, 1000), false, "shots at each delay (default 1); Ω is their weighted mean"},
        {"on_error", s::oneOf({"abort", "retry", "skip"}), false,
         "a point that fails: abort the sweep (default), retry it, or skip it (recorded failed)"},
        {"retries", s::integer(0, 100), false, "extra attempts per point with on_error retry (default 2)"},
        {"reconstruct", s::boolean(), false, "default true"},
        {"analyze", s::boolean(), false, "default true"},
        {"algorithm", s::oneOf({"admm-tv", "gap-tv", "pnp-ffdnet"}), false, "reconstruction algorithm (default admm-tv)"},
        {"iterations", s::integer(1, 100000), false, "solver iterations (default 60)"},
        {"rho", s::number(0, 1e6), false, "ADMM penalty"},
        {"lambda", s::number(0, 1e6), false, "step on the data-fidelity projection"},
        {"tv_weight", s::number(0, 1e6), false, "TV weight (default 0.05)"},
        {"label", s::string(), false, "free text kept with each shot (with the point and shot number)"},
        {"timeout_s", s::number(0.1, 86400), false, "each shot's own deadline (default 120)"}};
    methods_.add({"sweep.start", Role::kOperator,
                  "Sweep the delay: shots at each δt, Ω against δt, and the fit (time zero, chirp, τ0)",
                  startParams, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     return writeLater(ctx, [this, params = p.raw()](Reply reply) {
                         reply(sweeps_->start(params));
                     });
                 });
    const proto::ParamSpec id{"sweep_id", s::string(s::kMaxIdLength), true, "the sweep"};
    methods_.add({"sweep.get", Role::kObserver, "A sweep: state, points, fit", {id}, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     // On a reader: the sweep's lock may be held while its record is synced.
                     const std::string sweepId = p.at("sweep_id").get<std::string>();
                     return readLater(ctx, [this, sweepId] { return sweeps_->get(sweepId); });
                 });
    methods_.add({"sweep.list", Role::kObserver, "Sweeps, newest first, with their state",
                  {{"limit", s::integer(1, 10000), false, "at most this many (default 50)"}},
                  {{"type", "array"}}},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const auto limit = static_cast<std::size_t>(p.value("limit", 50));
                     return readLater(ctx, [this, limit]() -> Expected<Json> { return sweeps_->list(limit); });
                 });
    const std::pair<const char*, const char*> requests[] = {
        {"pause", "Pause a running sweep: its current point is cancelled and redone on resume; the "
                  "instruments are free while it is paused"},
        {"resume", "Resume a paused or interrupted sweep at its first point not done"},
        {"stop", "End a sweep after its current point (kept); the state is then done"},
        {"abort", "End a sweep now: its current point is discarded, the completed ones kept"}};
    for (const auto& [verb, summary] : requests) {
        const auto request = *sweep::requestFromString(verb);
        methods_.add({std::string("sweep.") + verb, Role::kOperator, summary, {id}, s::object()},
                     [this, request](CallContext& ctx, const Params& p) -> Expected<Json> {
                         return writeLater(ctx, [this, request, id = p.at("sweep_id").get<std::string>()](Reply reply) {
                             sweeps_->request(id, request, std::move(reply));
                         });
                     });
    }
}

}  // namespace cup::daemon

// sim.*: the simulated lab's truth and its fault knobs (present only with the in-process lab).
// Faults act in the simulated devices, below the drivers, so the drivers' own timeouts,
// retries and reconnects are what they exercise.
#include <cup/daemon/app.h>
#include <cup/sim/lab.h>

namespace cup::daemon {

namespace s = proto::schema;
using proto::Params;
using proto::Role;

void App::registerSimMethods() {
    methods_.add({"sim.get", Role::kObserver,
                  "The simulated world's truth: source, delay zero, photons, noise, faults", {},
                  s::object()},
                 [this](CallContext&, const Params&) -> Expected<Json> { return lab_->sim()->truth(); });
    methods_.add({"sim.inject_fault", Role::kOperator, "Make a simulated device misbehave",
                  {{"device", s::oneOf({"camera", "dmd", "stage", "streak"}), true, "which device"},
                   {"fault", s::oneOf({"no_reply", "disconnect", "latency_ms", "drop_frames",
                                       "protocol_error", "stale_reply"}),
                    true, "what goes wrong"},
                   {"value", s::integer(0, 1e9), false, "ms or count, where it applies"},
                   {"count", s::integer(1, 1e9), false, "calls it hits (default: until cleared)"}},
                  {{"type", "array"}}},
                 [this](CallContext&, const Params& p) -> Expected<Json> {
                     std::optional<std::int64_t> value, count;
                     if (p.has("value")) value = p.at("value").get<std::int64_t>();
                     if (p.has("count")) count = p.at("count").get<std::int64_t>();
                     return lab_->sim()->injectFault(p.at("device").get<std::string>(),
                                                     p.at("fault").get<std::string>(), value, count);
                 });
    methods_.add({"sim.clear_faults", Role::kOperator, "Clear the faults of one device or all",
                  {{"device", s::oneOf({"camera", "dmd", "stage", "streak"}), false, "default all"}},
                  {{"type", "array"}}},
                 [this](CallContext&, const Params& p) -> Expected<Json> {
                     std::optional<std::string> device;
                     if (p.has("device")) device = p.at("device").get<std::string>();
                     return lab_->sim()->clearFaults(device);
                 });
}

}  // namespace cup::daemon

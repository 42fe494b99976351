#pragma once
// What a sweep.start request asks for, checked before anything moves (API.md "sweeps"): the
// delays (a list, or start/stop/step), shots per point, the on_error policy, and the limits a
// request must respect — the configured maximum of points, the stage's travel and the aliasing
// limit of the current source. Every refusal is −32602 naming the field. Pure functions and
// value types; thread-safe.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>
#include <cup/core/lightspring.h>

namespace cup::daemon::sweep {

using Json = nlohmann::json;

enum class OnError { kAbort, kRetry, kSkip };
const char* toString(OnError policy);
std::optional<OnError> onErrorFromString(const std::string& name);

struct SweepPlan {
    std::vector<double> delaysFs;
    int shotsPerPoint = 1;
    OnError onError = OnError::kAbort;
    int retries = 0;  // extra attempts per point; only with kRetry (default 2)
};

// Where the plan must stay: the delays the stage can reach (its soft limits through its zero;
// unset when the driver does not know them) and the source whose rotation must stay below the
// aliasing limit at every delay.
struct SweepLimits {
    std::size_t maxPoints = 1000;
    std::optional<double> minDelayFs;
    std::optional<double> maxDelayFs;
    core::LightSpringSource source;
    double frameIntervalS = 2e-12;
};

// `params`: sweep.start's params (already checked against its schema for types and ranges).
Expected<SweepPlan> planSweep(const Json& params, const SweepLimits& limits);

// The largest |δt| (fs) whose rotation per frame stays below half the symmetry angle.
double aliasingLimitFs(const core::LightSpringSource& source, double frameIntervalS);

}  // namespace cup::daemon::sweep

#include "sweep_plan.h"

#include <cmath>
#include <numbers>

#include <cup/core/units.h>

namespace cup::daemon::sweep {

namespace {

// A range's point count is (stop − start)/step + 1; this slack keeps 0.1-fs steps whose
// quotient lands a rounding error below a whole number from losing their last point.
constexpr double kCountSlack = 1e-9;

std::string fs(double v) { return cup::toString(ErrorValue{v}) + " fs"; }

Expected<std::vector<double>> delaysFrom(const Json& p, std::size_t maxPoints) {
    const bool list = p.contains("delays_fs");
    const bool range = p.contains("start_fs") || p.contains("stop_fs") || p.contains("step_fs");
    if (list && range) {
        return Error::invalidParams("delays_fs", "either delays_fs or start_fs/stop_fs/step_fs",
                                    std::string("both"),
                                    "give the delays as a list (delays_fs) or as a range "
                                    "(start_fs, stop_fs, step_fs), not both");
    }
    if (list) {
        const Json& d = p["delays_fs"];
        if (d.empty()) {
            return Error::invalidParams("delays_fs", "at least one delay", std::string("[]"));
        }
        if (d.size() > maxPoints) {
            return Error::invalidParams(
                "delays_fs", "at most " + std::to_string(maxPoints) + " points (limits.max_sweep_points)",
                static_cast<std::int64_t>(d.size()));
        }
        std::vector<double> out;
        out.reserve(d.size());
        for (const Json& v : d) out.push_back(v.get<double>());
        return out;
    }
    if (!range) {
        return Error::invalidParams("delays_fs", "delays_fs, or start_fs, stop_fs and step_fs",
                                    std::string("neither"),
                                    "say where to sweep: delays_fs [a, b, …] or start_fs, stop_fs, step_fs");
    }
    for (const char* key : {"start_fs", "stop_fs", "step_fs"}) {
        if (!p.contains(key)) {
            return Error::invalidParams(key, "start_fs, stop_fs and step_fs together",
                                        std::string("missing"));
        }
    }
    const double start = p["start_fs"].get<double>();
    const double stop = p["stop_fs"].get<double>();
    const double step = p["step_fs"].get<double>();
    if (step == 0 || !std::isfinite(step)) {
        return Error::invalidParams("step_fs", "a non-zero step", step);
    }
    if (stop != start && (stop - start > 0) != (step > 0)) {
        return Error::invalidParams(
            "step_fs", std::string("a ") + (stop > start ? "positive" : "negative") +
                           " step (from " + fs(start) + " to " + fs(stop) + ")",
            step);
    }
    // Counted before anything is allocated: a tiny step must not build a huge list.
    const double span = (stop - start) / step;
    if (!(span + 1 <= static_cast<double>(maxPoints) + kCountSlack)) {
        return Error::invalidParams(
            "step_fs",
            "at most " + std::to_string(maxPoints) + " points (limits.max_sweep_points); " +
                "this range has " + cup::toString(ErrorValue{std::floor(span + kCountSlack) + 1}),
            step);
    }
    const auto count = static_cast<std::size_t>(std::floor(span + kCountSlack)) + 1;
    std::vector<double> out;
    out.reserve(count);
    // By multiplication, not accumulation: the last delay is stop, not stop ± a sum of errors.
    for (std::size_t k = 0; k < count; ++k) out.push_back(start + static_cast<double>(k) * step);
    return out;
}

}  // namespace

const char* toString(OnError policy) {
    switch (policy) {
        case OnError::kAbort: return "abort";
        case OnError::kRetry: return "retry";
        case OnError::kSkip: return "skip";
    }
    return "abort";
}

std::optional<OnError> onErrorFromString(const std::string& name) {
    if (name == "abort") return OnError::kAbort;
    if (name == "retry") return OnError::kRetry;
    if (name == "skip") return OnError::kSkip;
    return std::nullopt;
}

double aliasingLimitFs(const core::LightSpringSource& source, double frameIntervalS) {
    // |Ω| Δt_f < (2π/|l1 − l2|)/2 with Ω = C δt/(l1 − l2): the charges cancel, |δt| < π/(C Δt_f).
    const double c = core::chirp(source.tau, source.tau0);
    return units::secondsToFs(std::numbers::pi / (c * frameIntervalS));
}

Expected<SweepPlan> planSweep(const Json& p, const SweepLimits& limits) {
    SweepPlan plan;
    auto delays = delaysFrom(p, limits.maxPoints);
    if (!delays) return fail(std::move(delays).error());
    plan.delaysFs = std::move(*delays);

    plan.shotsPerPoint = p.value("shots_per_point", 1);
    if (plan.shotsPerPoint < 1) {
        return Error::invalidParams("shots_per_point", "at least 1", static_cast<std::int64_t>(plan.shotsPerPoint));
    }
    const std::string policy = p.value("on_error", std::string("abort"));
    auto onError = onErrorFromString(policy);
    if (!onError) return Error::invalidParams("on_error", "abort, retry or skip", policy);
    plan.onError = *onError;
    if (p.contains("retries")) {
        const auto retries = p["retries"].get<std::int64_t>();
        if (retries < 0) return Error::invalidParams("retries", "0 or more", retries);
        if (plan.onError != OnError::kRetry) {
            return Error::invalidParams("retries", "retries only with on_error retry", retries,
                                        "retries is the number of extra attempts per point with "
                                        "on_error retry; drop it or set on_error retry");
        }
        plan.retries = static_cast<int>(retries);
    } else if (plan.onError == OnError::kRetry) {
        plan.retries = 2;
    }

    auto sourceOk = core::validate(limits.source);
    if (!sourceOk) return fail(std::move(sourceOk).error());
    const double aliasFs = aliasingLimitFs(limits.source, limits.frameIntervalS);
    for (std::size_t k = 0; k < plan.delaysFs.size(); ++k) {
        const double d = plan.delaysFs[k];
        // A range runs one way from start_fs: a first delay that is out names start_fs, a later
        // one stop_fs (the end that has to come in).
        const std::string name = p.contains("delays_fs") ? "delays_fs[" + std::to_string(k) + "]"
                                 : k == 0                ? "start_fs"
                                                         : "stop_fs";
        if (!std::isfinite(d)) return Error::invalidParams(name, "a finite delay", d);
        if ((limits.minDelayFs && d < *limits.minDelayFs) || (limits.maxDelayFs && d > *limits.maxDelayFs)) {
            return Error::invalidParams(
                name,
                "a delay the stage can reach: " + fs(limits.minDelayFs.value_or(-INFINITY)) + " to " +
                    fs(limits.maxDelayFs.value_or(INFINITY)) + " (its soft limits through its zero)",
                d);
        }
        auto theory = core::rotationTheory(limits.source, units::fsToSeconds(d), limits.frameIntervalS);
        if (!theory || std::abs(theory->anglePerFrame) >= theory->symmetryAngle / 2) {
            return Error::invalidParams(
                name,
                "|δt| below the aliasing limit " + fs(aliasFs) + " of this source (l1 " +
                    std::to_string(limits.source.l1) + ", l2 " + std::to_string(limits.source.l2) +
                    ", τ " + cup::toString(ErrorValue{units::secondsToPs(limits.source.tau)}) + " ps, τ0 " +
                    cup::toString(ErrorValue{units::secondsToFs(limits.source.tau0)}) +
                    " fs) at a frame interval of " +
                    cup::toString(ErrorValue{units::secondsToPs(limits.frameIntervalS)}) + " ps",
                d);
        }
    }
    return plan;
}

}  // namespace cup::daemon::sweep

#include <cup/core/solver.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace cup::core {

namespace {

constexpr int kMaxIterations = 100000;
constexpr int kMaxTvIterations = 1000;

bool isWholeNumber(double v) { return std::isfinite(v) && v == std::floor(v); }

Status setInt(const std::string& name, double value, int lo, int hi, int& target) {
    if (!isWholeNumber(value) || value < lo || value > hi) {
        return Error::invalidParams(name,
                                    "a whole number from " + std::to_string(lo) + " to " +
                                        std::to_string(hi),
                                    value);
    }
    target = static_cast<int>(value);
    return ok();
}

Status setPositive(const std::string& name, double value, double hi, double& target) {
    if (!std::isfinite(value) || value <= 0 || value > hi) {
        return Error::invalidParams(name, "a positive number up to " + cup::toString(ErrorValue{hi}), value);
    }
    target = value;
    return ok();
}

Status setNonNegative(const std::string& name, double value, double hi, double& target) {
    if (!std::isfinite(value) || value < 0 || value > hi) {
        return Error::invalidParams(name, "a number from 0 to " + cup::toString(ErrorValue{hi}),
                                    value);
    }
    target = value;
    return ok();
}

Status setBool(const std::string& name, double value, bool& target) {
    if (value != 0.0 && value != 1.0) {
        return Error::invalidParams(name, "true or false (1 or 0)", value);
    }
    target = value != 0.0;
    return ok();
}

}  // namespace

Status SolverParams::set(const std::string& name, double value) {
    if (name == "iterations") return setInt(name, value, 1, kMaxIterations, iterations);
    if (name == "rho") return setPositive(name, value, 1e6, rho);
    if (name == "lambda") return setPositive(name, value, 2.0, lambda);
    if (name == "tv_weight") return setPositive(name, value, 1e6, tvWeight);
    if (name == "tv_iterations") return setInt(name, value, 1, kMaxTvIterations, tvIterations);
    if (name == "tv3d") return setBool(name, value, tv3d);
    if (name == "accelerate") return setBool(name, value, accelerate);
    if (name == "nonnegative") return setBool(name, value, nonnegative);
    if (name == "normalize") return setBool(name, value, normalize);
    if (name == "sigma_scale") return setPositive(name, value, 100.0, sigmaScale);
    if (name == "cycle_views") return setBool(name, value, cycleViews);
    if (name == "joint_tv") return setNonNegative(name, value, 10.0, jointTv);
    if (name == "normalized_init") {
        bool normalized = init == InitialEstimate::kNormalizedAdjoint;
        CUP_TRY(setBool(name, value, normalized));
        init = normalized ? InitialEstimate::kNormalizedAdjoint : InitialEstimate::kAdjoint;
        return ok();
    }
    return Error::invalidParams(
        "name",
        "one of iterations, rho, lambda, tv_weight, tv_iterations, tv3d, accelerate, "
        "nonnegative, normalize, normalized_init, sigma_scale, cycle_views, joint_tv",
        name, "unknown solver parameter '" + name + "'");
}

Status SolverParams::setSigmaSchedule(std::vector<double> schedule) {
    for (std::size_t k = 0; k < schedule.size(); ++k) {
        if (!std::isfinite(schedule[k]) || schedule[k] <= 0) {
            return Error::invalidParams("sigma_schedule[" + std::to_string(k) + "]",
                                        "a positive, finite denoiser strength", schedule[k]);
        }
    }
    sigmaSchedule = std::move(schedule);
    return ok();
}

Status SolverParams::validate() const {
    SolverParams copy = *this;
    CUP_TRY(copy.set("iterations", iterations));
    CUP_TRY(copy.set("rho", rho));
    CUP_TRY(copy.set("lambda", lambda));
    CUP_TRY(copy.set("tv_weight", tvWeight));
    CUP_TRY(copy.set("tv_iterations", tvIterations));
    CUP_TRY(copy.set("sigma_scale", sigmaScale));
    CUP_TRY(copy.set("joint_tv", jointTv));
    CUP_TRY(copy.setSigmaSchedule(sigmaSchedule));
    if (averageLast < 0 || averageLast > kMaxIterations) {
        return Error::invalidParams("average_last",
                                    "0 to " + std::to_string(kMaxIterations) + " estimates",
                                    static_cast<std::int64_t>(averageLast));
    }
    return ok();
}

double SolverParams::strengthAt(int iteration) const {
    if (sigmaSchedule.empty()) return tvWeight;
    const auto k = static_cast<std::size_t>(std::max(iteration, 0));
    return sigmaSchedule[std::min(k, sigmaSchedule.size() - 1)];
}

const char* toString(SolveStatus status) {
    switch (status) {
        case SolveStatus::kCompleted: return "completed";
        case SolveStatus::kCancelled: return "cancelled";
        case SolveStatus::kDiverged: return "diverged";
        case SolveStatus::kTimedOut: return "timed out";
    }
    return "unknown";
}

}  // namespace cup::core

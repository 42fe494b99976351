#pragma once
// The least-squares machinery of the model fit: the weighted residuals and the Ceres solve.
// Ceres (and the Eigen it brings) stay inside model_fit_solver.cpp, behind this header
// (TOOLCHAIN.md §9).

#include <array>
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "analysis/model_fit_forward.h"

namespace cup::core::fit {

// Residuals w·(y − model) over the forward model's region; w = 0 leaves a pixel out.
// Immutable; evaluate() may run concurrently.
class WeightedResiduals {
public:
    WeightedResiduals(const ForwardModel& model, std::vector<double> data,
                      std::vector<double> weights);

    std::size_t count() const { return data_.size(); }
    const ForwardModel& model() const { return *model_; }
    const std::vector<double>& data() const { return data_; }
    const std::vector<double>& weights() const { return weights_; }

    // jacobianColumns[p], where not null, receives ∂residual/∂params[p] (count() values).
    void evaluate(const ParamVector& params, double* residuals,
                  const std::array<double*, kParamCount>& jacobianColumns) const;

private:
    const ForwardModel* model_;
    std::vector<double> data_;
    std::vector<double> weights_;
};

// Which parameters are held, and the range each is plausible in. The ranges are checked after
// the fit, not imposed on it (see solveLeastSquares).
struct ParameterLimits {
    std::array<double, kParamCount> lower{};
    std::array<double, kParamCount> upper{};
    std::array<bool, kParamCount> fixed{};
};

int freeCount(const ParameterLimits& limits);
// Brings the free parameters into their plausible ranges (for a start).
void clampInto(const ParameterLimits& limits, ParamVector& params);

// Folds the model's sign symmetries: amplitudes, radii, pulse width and blur made positive (a
// sign flip of the cross term turns the phase by π), the phase wrapped into (−π, π].
void canonicalise(ParamVector& params, int l1, int l2);

struct SolveOutcome {
    int iterations = 0;
    bool converged = false;  // Ceres reported CONVERGENCE
    bool usable = false;     // the solution is a valid point (converged or ran out of iterations)
    std::string termination;
    double cost = 0;  // ½ Σ residual²
};

// Levenberg–Marquardt from `params` (updated in place, canonicalised), Ceres' output silenced;
// it stops when a step changes the cost by less than `functionTolerance` of it.
// A `deadline` bounds Ceres' time too (a shot's timeout_s): past it the solve stops where it is.
SolveOutcome solveLeastSquares(const WeightedResiduals& residuals, const ParameterLimits& limits,
                               int maxIterations, double functionTolerance, ParamVector& params,
                               const std::optional<std::chrono::steady_clock::time_point>& deadline = std::nullopt);

}  // namespace cup::core::fit

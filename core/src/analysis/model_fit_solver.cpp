#include "analysis/model_fit_solver.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <utility>

#include <ceres/ceres.h>

namespace cup::core::fit {

namespace {

// One residual block of all pixels, one parameter block per parameter: Ceres then hands over
// each Jacobian column contiguously, and none at all for a parameter held constant.
class LightSpringCost final : public ceres::CostFunction {
public:
    explicit LightSpringCost(const WeightedResiduals& residuals) : residuals_(residuals) {
        set_num_residuals(static_cast<int>(residuals.count()));
        for (int p = 0; p < kParamCount; ++p) mutable_parameter_block_sizes()->push_back(1);
    }

    bool Evaluate(double const* const* parameters, double* residuals,
                  double** jacobians) const override {
        ParamVector v{};
        for (std::size_t p = 0; p < kParamCount; ++p) v[p] = parameters[p][0];
        std::array<double*, kParamCount> columns{};
        if (jacobians != nullptr) {
            for (std::size_t p = 0; p < kParamCount; ++p) columns[p] = jacobians[p];
        }
        residuals_.evaluate(v, residuals, columns);
        double sum = 0;
        for (std::size_t k = 0; k < residuals_.count(); ++k) sum += residuals[k];
        return std::isfinite(sum);  // a failed step, not a failed fit
    }

private:
    const WeightedResiduals& residuals_;
};

// Ceres' function tolerance is relative to the current cost. On a frame whose noise the model
// overstates (a noise-free, ideal frame: χ² ≪ 1) the cost keeps shrinking by large fractions
// of itself along directions the data hardly constrain (alike arms), long after the changes
// stopped mattering, and the solve runs out of iterations. This also stops it when a step
// changes the cost by less than the tolerance of what a frame with χ² = 1 would cost.
class AbsoluteCostTolerance final : public ceres::IterationCallback {
public:
    explicit AbsoluteCostTolerance(double threshold) : threshold_(threshold) {}

    ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
        if (summary.iteration > 0 && summary.step_is_successful &&
            std::abs(summary.cost_change) < threshold_) {
            return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
        }
        return ceres::SOLVER_CONTINUE;
    }

private:
    double threshold_;
};

}  // namespace

int freeCount(const ParameterLimits& limits) {
    return static_cast<int>(std::count(limits.fixed.begin(), limits.fixed.end(), false));
}

void clampInto(const ParameterLimits& limits, ParamVector& p) {
    for (std::size_t k = 0; k < kParamCount; ++k) {
        if (!limits.fixed[k]) p[k] = std::clamp(p[k], limits.lower[k], limits.upper[k]);
    }
}

void canonicalise(ParamVector& p, int l1, int l2) {
    // The cross term goes as A1·A2·(1/w1)^|l1|·(1/w2)^|l2|: an odd number of sign flips among
    // those is the phase turned by π.
    const auto flips = [](double v, int power) { return v < 0 && power % 2 != 0; };
    const bool turned = flips(p[kAmplitude1], 1) != flips(p[kAmplitude2], 1);
    const bool turnedByRadii = flips(p[kRadius1], std::abs(l1)) != flips(p[kRadius2], std::abs(l2));
    if (turned != turnedByRadii) p[kPhase] += std::numbers::pi;
    p[kPhase] = std::remainder(p[kPhase], 2 * std::numbers::pi);
    for (int k : {kAmplitude1, kAmplitude2, kRadius1, kRadius2, kWidth, kBlur}) {
        p[static_cast<std::size_t>(k)] = std::abs(p[static_cast<std::size_t>(k)]);
    }
}

WeightedResiduals::WeightedResiduals(const ForwardModel& model, std::vector<double> data,
                                     std::vector<double> weights)
    : model_(&model), data_(std::move(data)), weights_(std::move(weights)) {}

void WeightedResiduals::evaluate(const ParamVector& params, double* residuals,
                                 const std::array<double*, kParamCount>& jacobianColumns) const {
    // The model and its derivatives land in the output buffers, then get weighted in place.
    model_->compute(params, residuals, jacobianColumns);
    const std::size_t n = count();
    for (std::size_t k = 0; k < n; ++k) residuals[k] = weights_[k] * (data_[k] - residuals[k]);
    for (double* column : jacobianColumns) {
        if (column == nullptr) continue;
        for (std::size_t k = 0; k < n; ++k) column[k] *= -weights_[k];
    }
}

SolveOutcome solveLeastSquares(const WeightedResiduals& residuals, const ParameterLimits& limits,
                               int maxIterations, double functionTolerance, ParamVector& params,
                               const std::optional<std::chrono::steady_clock::time_point>& deadline) {
    ceres::Problem::Options problemOptions;
    problemOptions.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problemOptions);
    std::vector<double*> blocks;
    for (double& p : params) blocks.push_back(&p);
    problem.AddResidualBlock(new LightSpringCost(residuals), nullptr, blocks);
    // No bounds: with bounds Ceres follows each step with a projected line search, one more
    // Jacobian per iteration (≈ 40 % of the fit's time). The model is even in the signs of the
    // amplitudes, radii, pulse width and blur, so nothing needs them; canonicalise() folds
    // the signs afterwards, and the plausible ranges are checked after the fit.
    for (std::size_t p = 0; p < kParamCount; ++p) {
        if (limits.fixed[p]) problem.SetParameterBlockConstant(blocks[p]);
    }

    ceres::Solver::Options options;
    options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    options.max_num_iterations = maxIterations;
    if (deadline) {
        const double left = std::chrono::duration<double>(*deadline - std::chrono::steady_clock::now()).count();
        options.max_solver_time_in_seconds = std::max(1e-3, left);
    }
    // One thread: the whole frame is one residual block, which Ceres evaluates on one thread
    // whatever num_threads says, while it would keep an N × 16 Jacobian scratch per thread.
    // The evaluation runs its own OpenMP team of ModelFitOptions::threads instead.
    options.num_threads = 1;
    options.function_tolerance = functionTolerance;
    options.gradient_tolerance = 1e-10;
    options.parameter_tolerance = 1e-8;
    options.minimizer_progress_to_stdout = false;
    options.logging_type = ceres::SILENT;
    AbsoluteCostTolerance absolute(functionTolerance * 0.5 *
                                   static_cast<double>(residuals.count()));
    options.callbacks.push_back(&absolute);

    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    const ModelContext& context = residuals.model().context();
    canonicalise(params, context.l1, context.l2);
    SolveOutcome out;
    out.iterations = static_cast<int>(summary.iterations.size());
    out.converged = summary.termination_type == ceres::CONVERGENCE ||
                    summary.termination_type == ceres::USER_SUCCESS;
    out.usable = summary.IsSolutionUsable();
    out.termination = summary.message;
    out.cost = summary.final_cost;
    return out;
}

}  // namespace cup::core::fit

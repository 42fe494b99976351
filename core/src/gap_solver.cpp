// GAP (generalised alternating projection, Yuan 2016) with a plug-in denoiser: project onto
// {x : A x = y} through the diagonal A Aᵀ, then denoise. The accelerated form adds the
// accumulated residual back, as the PnP-SCI reference does.
#include "gap_solver.h"

#include <cmath>

#include "iterate_mean.h"
#include "solver_common.h"

namespace cup::core {

GapSolver::GapSolver(std::string name, SolverParams params, std::unique_ptr<Denoiser> denoiser)
    : name_(std::move(name)), params_(std::move(params)), denoiser_(std::move(denoiser)) {}

Expected<SolveReport> GapSolver::solve(const MeasurementOperator& op, const Image& y, Cube& x,
                                       const SolveControl& control) {
    auto prepared = detail::prepareSolve(op, y, params_, 0.0, x);
    if (!prepared) return fail(std::move(prepared).error());
    const detail::SolveSetup& setup = *prepared;
    SolveReport report;
    denoiser_->startSolve();

    auto mean = detail::IterateMean::create(params_.averageLast, params_.iterations, x.shape());
    if (!mean) return fail(std::move(mean).error());
    Image ax = op.makeMeasurement();
    Image accumulated = op.makeMeasurement();  // y1 of the accelerated update
    const std::size_t m = ax.size();
    const float lambda = static_cast<float>(params_.lambda);
    for (int k = 0; k < params_.iterations; ++k) {
        if (auto interrupted = control.interruption()) {
            report.status = *interrupted;
            break;
        }
        {
            detail::Stopwatch watch(report.operatorSeconds);
            op.forward(x, ax);
        }
        // One pass over the measurement: residual of the current x, then the correction
        // (y1 − A x)/diag (accelerated) or (y − A x)/diag, written into `ax`.
        double residualSquared = 0;
        const float* yv = setup.y.data();
        const float* inv = setup.invDiag.data();
        float* a = ax.data();
        float* y1 = accumulated.data();
        for (std::size_t p = 0; p < m; ++p) {
            const float r = yv[p] - a[p];
            residualSquared += double(r) * r;
            if (params_.accelerate) {
                y1[p] += r;
                a[p] = (y1[p] - a[p]) * inv[p];
            } else {
                a[p] = r * inv[p];
            }
        }
        {
            detail::Stopwatch watch(report.operatorSeconds);
            op.adjointAccumulate(ax, lambda, x);
        }
        {
            detail::Stopwatch watch(report.denoiserSeconds);
            CUP_TRY(denoiser_->denoise(x, static_cast<float>(params_.strengthAt(k))));
        }
        if (params_.nonnegative) detail::clampNonNegative(x);
        mean->add(k, x);
        report.iterations = k + 1;
        const double residual = detail::relativeNorm(residualSquared, setup.yNorm);
        if (!std::isfinite(residual)) {
            report.status = SolveStatus::kDiverged;
            break;
        }
        if (control.progress) control.progress({k + 1, params_.iterations, residual});
    }
    mean->finish(x);
    if (report.status == SolveStatus::kCompleted && !detail::isFinite(x)) {
        report.status = SolveStatus::kDiverged;
    }
    detail::finishSolve(op, setup, x, report);
    return report;
}

}  // namespace cup::core

// ADMM with a plug-in denoiser, in the scaled form PnP-SCI uses:
//   x = z + λ Aᵀ((y − A z) / (diag(AAᵀ) + ρ)),  z = θ + b     (eq. 11, closed form)
//   θ = D_σ(x − b)                                            (eqs. 12/14)
//   b = b − (x − θ)                                           (eq. 13, scaled dual)
// θ is the estimate returned. ρ regularises the diagonal projection.
#include "admm_solver.h"

#include <cmath>

#include "iterate_mean.h"
#include "solver_common.h"

namespace cup::core {

AdmmSolver::AdmmSolver(std::string name, SolverParams params, std::unique_ptr<Denoiser> denoiser)
    : name_(std::move(name)), params_(std::move(params)), denoiser_(std::move(denoiser)) {}

Expected<SolveReport> AdmmSolver::solve(const MeasurementOperator& op, const Image& y,
                                        Cube& theta, const SolveControl& control) {
    auto prepared = detail::prepareSolve(op, y, params_, params_.rho, theta);
    if (!prepared) return fail(std::move(prepared).error());
    const detail::SolveSetup& setup = *prepared;
    SolveReport report;
    denoiser_->startSolve();

    auto zBuffer = Cube::create(theta.shape());
    if (!zBuffer) return fail(std::move(zBuffer).error());
    auto dualBuffer = Cube::create(theta.shape());
    if (!dualBuffer) return fail(std::move(dualBuffer).error());
    auto mean = detail::IterateMean::create(params_.averageLast, params_.iterations, theta.shape());
    if (!mean) return fail(std::move(mean).error());
    Cube& z = *zBuffer;        // θ + b, then the data-consistent x
    Cube& dual = *dualBuffer;  // b
    // A θ, A b and A x are tracked in measurement space: A x = A z + λ diag ⊙ r exactly (A Aᵀ
    // is diagonal), so one forward per iteration (of the new θ) gives both the next A z and
    // the true residual of the estimate.
    Image aTheta = op.makeMeasurement();
    Image aDual = op.makeMeasurement();
    Image correction = op.makeMeasurement();
    {
        detail::Stopwatch watch(report.operatorSeconds);
        op.forward(theta, aTheta);
    }
    const Image& diag = op.diagAAt();
    const std::size_t n = theta.size();
    const std::size_t m = aTheta.size();
    const float lambda = static_cast<float>(params_.lambda);

    for (int k = 0; k < params_.iterations; ++k) {
        if (auto interrupted = control.interruption()) {
            report.status = *interrupted;
            break;
        }
        float* zp = z.data();
        float* tp = theta.data();
        float* bp = dual.data();
#pragma omp parallel for simd schedule(static)
        for (std::size_t p = 0; p < n; ++p) zp[p] = tp[p] + bp[p];
        // r = (y − A z) / (diag + ρ).
        float* r = correction.data();
        float* at = aTheta.data();
        float* ab = aDual.data();
        for (std::size_t p = 0; p < m; ++p) {
            const float az = at[p] + ab[p];
            r[p] = (setup.y.data()[p] - az) * setup.invDiag.data()[p];
            // A x − A b = A θ + λ diag r: keep it in ab until the new A θ is known.
            ab[p] = at[p] + lambda * diag.data()[p] * r[p];
        }
        {
            detail::Stopwatch watch(report.operatorSeconds);
            op.adjointAccumulate(correction, lambda, z);
        }
#pragma omp parallel for simd schedule(static)
        for (std::size_t p = 0; p < n; ++p) tp[p] = zp[p] - bp[p];
        {
            detail::Stopwatch watch(report.denoiserSeconds);
            CUP_TRY(denoiser_->denoise(theta, static_cast<float>(params_.strengthAt(k))));
        }
        if (params_.nonnegative) detail::clampNonNegative(theta);
        mean->add(k, theta);
#pragma omp parallel for simd schedule(static)
        for (std::size_t p = 0; p < n; ++p) bp[p] -= zp[p] - tp[p];
        {
            detail::Stopwatch watch(report.operatorSeconds);
            op.forward(theta, aTheta);
        }
        // A b_new = A b − A x + A θ_new = A θ_new − (A x − A b), and ab holds A x − A b.
        double residualSquared = 0;
        for (std::size_t p = 0; p < m; ++p) {
            ab[p] = at[p] - ab[p];
            const float res = setup.y.data()[p] - at[p];
            residualSquared += double(res) * res;
        }

        report.iterations = k + 1;
        const double residual = detail::relativeNorm(residualSquared, setup.yNorm);
        if (!std::isfinite(residual)) {
            report.status = SolveStatus::kDiverged;
            break;
        }
        if (control.progress) control.progress({k + 1, params_.iterations, residual});
    }
    mean->finish(theta);
    if (report.status == SolveStatus::kCompleted && !detail::isFinite(theta)) {
        report.status = SolveStatus::kDiverged;
    }
    detail::finishSolve(op, setup, theta, report);
    return report;
}

}  // namespace cup::core

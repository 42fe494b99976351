#pragma once
// Reconstruction solvers chosen by name (`gap-tv`, `admm-tv`, `pnp-gap`, `pnp-admm`): each checks
// a stop token every iteration, reports progress through a callback, and returns a report. Not
// converging is a status in the report, not an error (as Eigen's solvers do). A Solver instance
// is thread-bound: it owns its denoiser's scratch memory.

#include <chrono>
#include <functional>
#include <optional>
#include <map>
#include <memory>
#include <stop_token>
#include <string>
#include <vector>

#include <cup/core/denoiser.h>
#include <cup/core/operator.h>

namespace cup::core {

// How the first estimate x0 is formed from y.
enum class InitialEstimate {
    kAdjoint,            // Aᵀ y, as the PnP-SCI reference code does (its GAP-TV figures)
    kNormalizedAdjoint,  // Aᵀ(y / diag(AAᵀ)): the right scale when many frames overlap (CUP)
};

struct SolverParams {
    int iterations = 40;
    double rho = 0.01;        // ADMM penalty (PnP-SCI's eta: regularises the diagonal projection)
    double lambda = 1.0;      // step on the data-fidelity projection (GAP and ADMM)
    double tvWeight = 0.3;    // TV weight in the cube's units (skimage normalisation)
    int tvIterations = 5;     // Chambolle iterations per denoiser call
    bool tv3d = false;        // 3-D TV over (frame, row, column) instead of per frame
    bool accelerate = true;   // GAP's accelerated update (Yuan 2016)
    bool nonnegative = true;  // clamp the estimate at 0 after each denoising step
    // Normalise the data so that the initial estimate Aᵀ(y / diag) peaks at 1 (and scale
    // back): makes TV weights independent of the photon level. Off for the SCI benchmark,
    // whose reference runs on data / 255 unnormalised.
    bool normalize = true;
    InitialEstimate init = InitialEstimate::kAdjoint;
    // Denoiser strength per iteration for PnP (σ, or TV weight); empty = tvWeight throughout.
    // A shorter schedule than `iterations` holds its last value.
    std::vector<double> sigmaSchedule;
    // Multiplies pnp-ffdnet's default schedule (not one given in sigmaSchedule). Natural video
    // (the SCI benchmark) wants 1; light springs, smooth fields of 32 overlapping frames, want a
    // stronger prior that grows as the shot dims: lightSpringSigmaScale (light_spring_prior.h).
    double sigmaScale = 1.0;
    // pnp-ffdnet denoises call k in the k-th dihedral view (ViewCyclingDenoiser) and returns
    // the mean of its estimates over the last cycle of views in its final σ stage.
    bool cycleViews = true;
    // pnp-ffdnet follows each CNN call with a 3-D TV step of weight jointTv × σ
    // (JointTvDenoiser): the temporal prior a frame-wise CNN lacks. 0 = the CNN alone, the
    // paper's recipe and the daemon's (the TV step smooths a light spring's rotation).
    double jointTv = 0.0;
    // A completed solve returns the mean of its last `averageLast` estimates (0 or 1: the last
    // one). Not an API parameter: pnp-ffdnet sets it with `cycle_views`.
    int averageLast = 0;

    // Sets a parameter by its API name (`iterations`, `rho`, `lambda`, `tv_weight`,
    // `tv_iterations`, `tv3d`, `accelerate`, `nonnegative`, `normalize`, `normalized_init`,
    // `sigma_scale`, `cycle_views`, `joint_tv`); bad names and out-of-range values are errors
    // naming the field.
    Status set(const std::string& name, double value);
    Status setSigmaSchedule(std::vector<double> schedule);
    Status validate() const;
    double strengthAt(int iteration) const;
};

// kTimedOut: the control's deadline passed; like kCancelled, the estimate is the last one.
enum class SolveStatus { kCompleted, kCancelled, kDiverged, kTimedOut };
const char* toString(SolveStatus status);

struct SolveReport {
    SolveStatus status = SolveStatus::kCompleted;
    int iterations = 0;
    double residual = 0.0;  // ‖y − A x‖ / ‖y‖ of the returned estimate
    double seconds = 0.0;
    double operatorSeconds = 0.0;  // time in A and Aᵀ
    double denoiserSeconds = 0.0;  // time in the denoiser
};

struct Progress {
    int iteration = 0;  // 1-based, iterations done
    int total = 0;
    // ‖y − A x‖ / ‖y‖ at no extra cost: ADMM's of its estimate after this iteration; GAP's of
    // the estimate this iteration started from (GAP forms A x only there).
    double residual = 0.0;
};

struct SolveControl {
    std::stop_token stop;                          // checked once per iteration
    std::function<void(const Progress&)> progress;  // called once per iteration, may be empty
    // Checked once per iteration too: a shot's timeout_s bounds its reconstruction, not only
    // the stages around it.
    std::optional<std::chrono::steady_clock::time_point> deadline;

    // Why the solve must end now (kCancelled, kTimedOut), or nullopt to go on.
    std::optional<SolveStatus> interruption() const {
        if (stop.stop_requested()) return SolveStatus::kCancelled;
        if (deadline && std::chrono::steady_clock::now() >= *deadline) return SolveStatus::kTimedOut;
        return std::nullopt;
    }
};

class Solver {
public:
    virtual ~Solver() = default;
    virtual std::string name() const = 0;
    // Reconstructs x from y. `x` is resized to the operator's cube shape. Bad input (wrong
    // shapes, NaN/Inf in y) is an Error; cancellation is a report status.
    virtual Expected<SolveReport> solve(const MeasurementOperator& op, const Image& y, Cube& x,
                                        const SolveControl& control = {}) = 0;
};

// Names the registry knows, for help texts and validation messages.
std::vector<std::string> solverNames();

// Builds a solver by name. `pnp-gap` and `pnp-admm` use `denoiser` (TV with the params'
// settings if null) with the σ schedule; the TV solvers ignore it. `pnp-ffdnet` is PnP-ADMM
// with the learned denoiser (cnn_denoiser.h; `denoiser` overrides the default model) and, when
// the params give no σ schedule, PnP-SCI's 50/25/12/6 (of 255) in four equal stages; with
// `cycleViews` its model cycles through the dihedral views and the result is the mean of the
// last cycle (at most) of the final stage; with `jointTv` > 0 a 3-D TV step follows each CNN
// call. A missing model is an Error naming the file.
Expected<std::unique_ptr<Solver>> makeSolver(const std::string& name, const SolverParams& params,
                                             std::unique_ptr<Denoiser> denoiser = nullptr);

}  // namespace cup::core

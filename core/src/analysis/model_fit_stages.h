#pragma once
// The fit's stages, from the scan's candidates to one solution: each candidate start is
// solved with weights from its own model (never from the data: Poisson weights taken from the
// data favour pixels that fluctuated low and bias the amplitudes down), then refitted with
// weights from that first result, in a beam box and with blur taps that fit it.

#include <cup/core/model_fit.h>

#include <memory>
#include <vector>

#include "analysis/model_fit_forward.h"
#include "analysis/model_fit_input.h"
#include "analysis/model_fit_solver.h"
#include "analysis/model_fit_start.h"

namespace cup::core::fit {

inline constexpr double kBoxMargin = 4;  // px beyond the beam's 1e-5 contour

// One configuration of the problem: the model over a box, the data and weights of its region.
struct Setup {
    std::shared_ptr<ForwardModel> model;
    std::unique_ptr<WeightedResiduals> residuals;
    std::size_t usedPixels = 0;  // weight > 0
};

// Weights from the noise model at `weightModel`'s prediction (at the data when null).
// `reuse`, when it covers the same box and blur taps, saves its buffers a fresh allocation.
Setup makeSetup(const ModelFitInput& in, const ModelContext& context, const NoiseModel& noise,
                const Box& box, int blurRadius, const ParamVector* weightModel,
                const std::shared_ptr<ForwardModel>& reuse = nullptr);

// Blur taps for a start σ, with room for the fit to widen it by 20 % without a new model.
int blurRadiusWithRoom(double sigma);

struct Solution {
    std::shared_ptr<ForwardModel> model;  // the last stage's, for the final evaluation
    ParamVector params{};
    Box box;
    int blurRadius = 0;
    SolveOutcome last;
    int iterations = 0;  // all stages and candidates
    double reducedCost = 0;
    bool usable = false;
};

// The scan's first candidate is solved in full; only if it does not explain the frame are the
// others probed with a few iterations each, and the best of all is carried on. A `dark` frame
// (no light above the noise) gets one short try, to say what was there. `shape` holds the
// start's shapes (radii, centre, envelope, blur); `scanModel` the scan's forward model.
// `probeAll`: every candidate is probed, and the best under one common set of weights is
// carried on (for a second look, when the first answer is already in doubt).
Solution solveCandidates(const std::vector<BeatCandidate>& candidates, const ParamVector& shape,
                         bool dark, const ModelFitInput& in, const ModelContext& context,
                         const NoiseModel& noise, const ParameterLimits& limits,
                         const std::shared_ptr<ForwardModel>& scanModel, bool probeAll = false);

}  // namespace cup::core::fit

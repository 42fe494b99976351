#include "analysis/model_fit_stages.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "analysis/model_fit_spatial.h"
#include "analysis/model_fit_temporal.h"

namespace cup::core::fit {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDefaultBlurSigma = 0.6;
// |Δcost|/cost below which a solve stops. The final one: 1e-8 is Δχ² ~ 1e-3 on a 10⁵-pixel
// frame, far below any parameter's standard error; the first solve only feeds the weights of
// the second.
constexpr double kFinalTolerance = 1e-8;
constexpr double kFirstTolerance = 1e-6;
constexpr int kSwapIterations = 5;    // enough to tell the two labellings of alike arms apart
constexpr int kProbeIterations = 12;  // to rank rival starts, or to end a hopeless frame's fit
// The first solve weighs by the start's model, so its χ² reads high (1.1–1.3 on good frames,
// ≥ 15 from a wrong δω): up to this factor over the threshold the first candidate stands...
constexpr double kAcceptChi2 = 2;
// ...and this far above it there is no light spring, and no polish is spent on the frame.
constexpr double kHopelessChi2 = 3;

bool contains(const Box& outer, const Box& inner) {
    return inner.row0 >= outer.row0 && inner.col0 >= outer.col0 &&
           inner.row0 + inner.rows <= outer.row0 + outer.rows &&
           inner.col0 + inner.cols <= outer.col0 + outer.cols;
}

double reducedCost(const SolveOutcome& outcome, const Setup& s, const ParameterLimits& limits) {
    const double dof = std::max(1.0, static_cast<double>(s.usedPixels) - freeCount(limits));
    return outcome.usable ? 2 * outcome.cost / dof : kInf;
}

Solution beginSolution(const ParamVector& start, const ModelContext& context,
                       const ParameterLimits& limits, const std::shared_ptr<ForwardModel>& reuse) {
    Solution a;
    a.model = reuse;
    a.params = start;
    clampInto(limits, a.params);
    a.box = beamBox(a.params, context, kBoxMargin);
    a.blurRadius = blurRadiusWithRoom(a.params[kBlur]);
    a.reducedCost = kInf;
    return a;
}

// Weighs by the start's model (its shapes and the scan's linear fit).
void firstSolve(Solution& a, int maxIterations, const ModelFitInput& in,
                const ModelContext& context, const NoiseModel& noise,
                const ParameterLimits& limits) {
    const ParamVector weightModel = a.params;
    const Setup s = makeSetup(in, context, noise, a.box, a.blurRadius, &weightModel, a.model);
    a.model = s.model;
    // The arms' offset held at its start (0) here: from a round start, an elliptical beam's
    // stretch is first taken up by the arms pulling apart along it (with their radii and
    // amplitudes evened out), a minimum 5 % off in Ω whose χ² is only ~1.07; with the offset
    // held the ellipticity takes the stretch, and the final solve frees the (sub-pixel) offset.
    ParameterLimits held = limits;
    held.fixed[kOffsetX] = held.fixed[kOffsetY] = true;
    a.last = solveLeastSquares(*s.residuals, held, maxIterations, kFirstTolerance, a.params,
                               in.options.deadline);
    a.iterations += a.last.iterations;
    a.reducedCost = reducedCost(a.last, s, held);
}

// Weighs by the first solve's result, in a box and with taps that fit it.
void finalSolve(Solution& a, bool quick, const ModelFitInput& in, const ModelContext& context,
                const NoiseModel& noise, const ParameterLimits& limits) {
    // Only a change forces a new model (and its buffers).
    if (!contains(a.box, beamBox(a.params, context, 1.0))) {
        a.box = beamBox(a.params, context, kBoxMargin);
    }
    a.blurRadius = std::max(a.blurRadius, blurRadiusFor(a.params[kBlur]));
    // A frame the model cannot describe gets no polish: it will be reported untrusted anyway.
    const bool hopeless = quick || !(a.reducedCost <= kHopelessChi2 * in.options.chi2Threshold);
    const int maxIterations = hopeless ? kProbeIterations : in.options.maxIterations;
    const ParamVector weightModel = a.params;
    const Setup s = makeSetup(in, context, noise, a.box, a.blurRadius, &weightModel, a.model);
    a.model = s.model;
    a.last = solveLeastSquares(*s.residuals, limits, maxIterations, kFinalTolerance, a.params,
                               in.options.deadline);
    a.iterations += a.last.iterations;
    // With |l1| = |l2| the arms are interchangeable but for the ±δt/2 offset of their
    // envelopes, which the path from the start cannot see: try the other labelling under the
    // same weights. (Comparing the two costs without a solve is not enough: each labelling's
    // optimum shifts the arms' offset a little to make up for the other.)
    if (std::abs(context.l1) == std::abs(context.l2) && context.halfDelayPerBeat != 0 &&
        a.last.usable && !hopeless) {
        ParamVector swapped = a.params;
        std::swap(swapped[kAmplitude1], swapped[kAmplitude2]);
        std::swap(swapped[kRadius1], swapped[kRadius2]);
        swapped[kOffsetX] = -swapped[kOffsetX];
        swapped[kOffsetY] = -swapped[kOffsetY];
        const SolveOutcome other =
            solveLeastSquares(*s.residuals, limits, kSwapIterations, kFinalTolerance, swapped,
                              in.options.deadline);
        a.iterations += other.iterations;
        if (other.usable && other.cost < a.last.cost) {
            a.params = swapped;
            a.last.cost = other.cost;
        }
    }
    a.reducedCost = reducedCost(a.last, s, limits);
}

ParamVector candidateStart(const BeatCandidate& c, const ParamVector& shape,
                           const ModelContext& context) {
    ParamVector p = shape;
    p[kBeat] = c.beat;
    p[kPhase] = c.phase;
    p[kAmplitude1] = c.amplitude1;
    p[kAmplitude2] = c.amplitude2;
    p[kBackground] = c.background;
    if (std::abs(context.l1) == std::abs(context.l2)) {
        // Alike arms from an equal start sit on the saddle between the two labellings and
        // creep off it; a small tilt (the lab's usual one: arm 2 dimmer and wider) avoids that,
        // and the labelling is checked at the end anyway.
        p[kAmplitude1] *= 1.05;
        p[kAmplitude2] *= 0.95;
        p[kRadius1] *= 0.97;
        p[kRadius2] *= 1.03;
    }
    return p;
}

}  // namespace

Setup makeSetup(const ModelFitInput& in, const ModelContext& context, const NoiseModel& noise,
                const Box& box, int blurRadius, const ParamVector* weightModel,
                const std::shared_ptr<ForwardModel>& reuse) {
    Setup s;
    const bool same = reuse != nullptr && reuse->blurRadius() == blurRadius &&
                      reuse->box().row0 == box.row0 && reuse->box().col0 == box.col0 &&
                      reuse->box().rows == box.rows && reuse->box().cols == box.cols;
    s.model = same ? reuse
                   : std::make_shared<ForwardModel>(context, in.mask, box, blurRadius,
                                                    in.options.threads);
    const Region& r = s.model->region();
    std::vector<double> data(r.size());
    for (std::size_t rr = 0; rr < r.rows; ++rr) {
        const float* row = in.measurement.row(r.row0 + rr) + r.col0;
        for (std::size_t cc = 0; cc < r.cols; ++cc) data[rr * r.cols + cc] = row[cc];
    }
    std::vector<double> level = data;
    if (weightModel != nullptr) s.model->compute(*weightModel, level.data(), {});
    std::vector<double> weights(r.size());
    for (std::size_t k = 0; k < r.size(); ++k) {
        weights[k] = isSaturated(in.options, data[k]) ? 0.0 : noise.weight(level[k]);
        if (weights[k] > 0) ++s.usedPixels;
    }
    s.residuals =
        std::make_unique<WeightedResiduals>(*s.model, std::move(data), std::move(weights));
    return s;
}

int blurRadiusWithRoom(double sigma) {
    return blurRadiusFor(1.2 * std::max(sigma, kDefaultBlurSigma));
}

Solution solveCandidates(const std::vector<BeatCandidate>& candidates, const ParamVector& shape,
                         bool dark, const ModelFitInput& in, const ModelContext& context,
                         const NoiseModel& noise, const ParameterLimits& limits,
                         const std::shared_ptr<ForwardModel>& scanModel, bool probeAll) {
    Solution best = beginSolution(shape, context, limits, scanModel);
    bool bestComplete = false;  // its first solve ran to its end, not cut short as a probe
    int iterations = 0;
    std::vector<Solution> probed;
    for (std::size_t k = 0; k < candidates.size(); ++k) {
        Solution a = beginSolution(candidateStart(candidates[k], shape, context), context, limits,
                                   scanModel);
        const bool probe = k > 0 || probeAll;
        // The scan's best is solved in full only while it heads for an acceptable fit: a wrong
        // start (a one-petal frame's scan may favour the mirrored δω) would otherwise spend
        // every iteration there before its rivals were even probed.
        const int firstIterations = std::min(kProbeIterations, in.options.maxIterations);
        firstSolve(a, probe || dark ? kProbeIterations : firstIterations, in, context, noise,
                   limits);
        bool complete =
            !probe && (a.last.converged || in.options.maxIterations <= kProbeIterations);
        if (!probe && !dark && !complete &&
            a.reducedCost <= kAcceptChi2 * in.options.chi2Threshold) {
            firstSolve(a, std::max(1, in.options.maxIterations - a.iterations), in, context,
                       noise, limits);
            complete = true;
        }
        iterations += a.iterations;
        a.iterations = 0;
        if (probeAll) {
            if (a.reducedCost < kInf) probed.push_back(a);
            continue;
        }
        if (a.reducedCost < best.reducedCost) {
            best = a;
            bestComplete = complete;
        }
        if (dark || (k == 0 && a.last.converged &&
                     a.reducedCost <= kAcceptChi2 * in.options.chi2Threshold)) {
            break;
        }
    }
    if (!probed.empty()) {
        // Each probe's χ² is under weights from its own start, which on a frame whose petals
        // carry little of the light (fast rotation) ranks a wrong δω as well as the right
        // one. Under one set of weights the costs compare like with like.
        Box all = probed.front().box;
        int taps = probed.front().blurRadius;
        for (const Solution& a : probed) {
            const std::size_t r1 = std::max(all.row0 + all.rows, a.box.row0 + a.box.rows);
            const std::size_t c1 = std::max(all.col0 + all.cols, a.box.col0 + a.box.cols);
            all.row0 = std::min(all.row0, a.box.row0);
            all.col0 = std::min(all.col0, a.box.col0);
            all.rows = r1 - all.row0;
            all.cols = c1 - all.col0;
            taps = std::max(taps, a.blurRadius);
        }
        const Setup common =
            makeSetup(in, context, noise, all, taps, &probed.front().params, nullptr);
        std::vector<double> r(common.residuals->count());
        double lowest = kInf;
        for (const Solution& a : probed) {
            common.residuals->evaluate(a.params, r.data(), {});
            double cost = 0;
            for (double v : r) cost += v * v;
            if (cost < lowest) {
                lowest = cost;
                best = a;
            }
        }
        bestComplete = false;
    }
    best.usable = best.reducedCost < kInf;
    if (best.usable) {
        if (!bestComplete && !dark)
            firstSolve(best, in.options.maxIterations, in, context, noise, limits);
        finalSolve(best, dark, in, context, noise, limits);
        best.usable = best.reducedCost < kInf;
    } else {
        best.last.termination = "no start gave a usable solution";
    }
    best.iterations += iterations;
    return best;
}

}  // namespace cup::core::fit

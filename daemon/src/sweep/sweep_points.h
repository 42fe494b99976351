#pragma once
// From a sweep's shots to its fit: each point's Ω ± σ from its shots, trusted shots only, and
// the line through the trusted points, with what was left out and why (API.md sweep `fit`).
// A shot is trusted when its analysis says so (a trusted model fit); the reconstruction
// route's Ω is biased by tens of per cent, and a stderr that estimates that bias still does
// not make it a point to fit a line through. Pure functions; thread-safe.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/lightspring.h>
#include <cup/core/sweep_fit.h>

#include "sweep_record.h"

namespace cup::daemon::sweep {

struct ShotOmega {
    std::string shotId;
    double omegaDegPerPs = 0;
    double omegaStderrDegPerPs = 0;  // NaN: unknown
    bool trusted = false;
};

// A shot summary's Ω (nullopt: none reported). Its trust is analysis.trusted; a summary from
// a cupd before that field trusts method "model-fit" alone.
std::optional<ShotOmega> shotOmega(const Json& shot);

// Weighted by 1/σ² when every shot has a σ; the standard error is the larger of the propagated
// one and the scatter's (shots that disagree beyond their σ). NaN for no shots.
void combineShots(const std::vector<double>& omega, const std::vector<double>& stderrs,
                  double& mean, double& se);

// The point's Ω ± σ from its trusted shots; the untrusted ones are named in
// point.untrustedShotIds. With no trusted shot the point keeps the Ω of all (for the plot)
// and is untrusted itself.
void combinePoint(const std::vector<ShotOmega>& shots, PointRecord& point);

// The fit's input: the ok points with an Ω, each marked trusted or not, with the source's
// charges and τ; `indices` gets each input point's index into r.points.
core::SweepFitInput fitInput(const SweepRecord& r, const core::LightSpringSource& source,
                             std::vector<std::size_t>& indices);

// sweep `fit`: the line's figures, the delays of its input points, and `left_out`: one entry
// per point with an untrusted shot, {point, delay_fs, shot_ids, whole_point} (whole_point:
// the point itself is out of the line; else it stands on its trusted shots alone).
Json fitJson(const core::SweepFit& fit, const SweepRecord& r,
             const std::vector<std::size_t>& indices);

}  // namespace cup::daemon::sweep

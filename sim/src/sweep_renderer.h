#pragma once
// The continuous streak sweep: the masked scene, a weighted sum of basis images, lands on the
// sensor at a row offset that grows with time. Each sample is shifted by its fractional
// offset with linear interpolation along the rows (a one-pixel-wide image row overlapping two
// sensor rows); whatever lands beyond the sensor's rows is lost. Pure functions; thread-safe.

#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include <cup/core/cube.h>

namespace cup::sim {

inline constexpr std::size_t kMaxBasisImages = 4;

// One instant of the sweep: where the image lands and the weight of each basis image
// (the sub-step's share of its frame folded in).
struct SweepSample {
    double rowOffset = 0;
    std::array<double, kMaxBasisImages> weights{};
};

// A time on the sweep and its share of the integral, in frame units (a frame's sub-steps
// share 1 between them).
struct SubStep {
    double time = 0;
    double rowOffset = 0;
    double weight = 0;
};

// How the tube's sweep departs from the nominal one (world_config.h, PHYSICS.md "Beyond the
// default world"): all zero is the nominal sweep.
struct SweepDistortion {
    double speedError = 0;      // e
    double nonlinearity = 0;    // η
    double focusRowOffset = 0;  // rows
};

// Rows the distorted sweep puts light arriving at `time` (s from the window's centre) below
// the nominal sweep's s·(t/Δt_f + (B−1)/2): d + e v t + η (R/2)(2t/T)², v = s/Δt_f,
// T = B Δt_f, R = v(1 + e)T. Exactly 0 for the nominal sweep.
double sweepRowsBeyondNominal(const SweepDistortion& distortion, std::size_t frames,
                              double frameInterval, double shear, double time);

// Operate mode: frame k spans offsets [s k − s/2, s k + s/2] and times around
// (k − (B−1)/2) Δt_f; `substeps` mid-points each. One sub-step = each frame's mid time. The
// offsets carry `distortion` (the times are the true ones: the sweep lasts T either way).
std::vector<SubStep> operateSubSteps(std::size_t frames, double frameInterval, double shear,
                                     int substeps, const SweepDistortion& distortion = {});

// sensor = Σ_q shift(Σ_b weights_qb · basis_b, rowOffset_q). All basis images share one shape
// (H × W, W = sensor width); 1 to 4 of them.
void integrateSweep(std::span<const core::Image* const> basis, std::span<const SweepSample> samples,
                    core::Image& sensor);

}  // namespace cup::sim

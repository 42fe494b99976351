#pragma once
// The fit's parameter vector, in the units the solver works in: times in frame intervals, angles
// in radians, lengths in pixels. Frame units keep the Jacobian's columns within a few orders of
// magnitude of each other, which Ceres' Jacobi scaling then evens out.

#include <cup/core/model_fit.h>

#include <array>
#include <cstddef>

namespace cup::core::fit {

enum Param : int {
    kBeat = 0,    // q = δω·Δt_f, rad per frame
    kPhase,       // petal phase at the envelope peak, rad (φ + q·c): less tied to kCentreT
    kCentreT,     // c = t_c / Δt_f, frames from the window centre
    kWidth,       // τ / Δt_f, intensity FWHM in frames
    kAmplitude1,  // A1
    kRadius1,     // w1, px
    kAmplitude2,
    kRadius2,
    kCentreX,     // column
    kCentreY,     // row
    kOffsetX,     // arm 2 minus arm 1, px, x right
    kOffsetY,     // px, y up
    kEllipCos,    // ε cos 2·axis: Cartesian, so that the axis is not undefined at ε = 0
    kEllipSin,    // ε sin 2·axis
    kBackground,  // ADU
    kBlur,        // σ, px
    kParamCount
};
inline constexpr int kTemporalFirst = kBeat;
inline constexpr int kTemporalCount = 4;
inline constexpr int kSpatialFirst = kAmplitude1;
inline constexpr int kSpatialCount = 10;

// The scene's separable terms: each is a spatial map times a function of time.
enum Term : int { kTermArm1 = 0, kTermArm2, kTermCos, kTermSin, kTermCount };

using ParamVector = std::array<double, kParamCount>;

// Names in ModelFitResult::parameters, by index.
const char* parameterName(int index);

// The time axis in the solver's units: o(T) = centre + speed·T + curvature·T² rows at T frames
// from the window centre, over |T| < B/2.
struct SweepAxis {
    double centre = 15.5;  // rows
    double speed = 1;      // rows per frame
    double curvature = 0;  // rows per frame²

    double offset(double frames) const { return centre + speed * frames + curvature * frames * frames; }
    double slope(double frames) const { return speed + 2 * curvature * frames; }
    // The time (frames) at which the sweep reaches offset o.
    double timeAt(double o) const;
};

// What the model needs besides the parameters.
struct ModelContext {
    int l1 = 1;
    int l2 = -1;
    std::size_t frames = 32;
    double shear = 1;              // rows per frame
    double frameInterval = 2e-12;  // s
    SweepAxis sweep;
    // h = κ q: the arms' envelopes sit at c ∓ h frames (δt/2 = δω/(2C)); 0 when τ0 is unknown.
    double halfDelayPerBeat = 0;
    bool sech2Envelope = false;  // ModelFitInput::envelope
    std::size_t sceneHeight = 0;
    std::size_t sceneWidth = 0;
    std::size_t measurementHeight = 0;
};

ParamVector toInternal(const LightSpringModelParameters& p, const ModelContext& context);
LightSpringModelParameters toPublic(const ParamVector& v, const ModelContext& context);

// Measurement rows for a scene of `sceneHeight` rows: H + round(s(B − 1)).
std::size_t measurementRows(std::size_t sceneHeight, std::size_t frames, double shear);

}  // namespace cup::core::fit

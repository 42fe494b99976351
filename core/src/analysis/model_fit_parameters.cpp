#include "analysis/model_fit_parameters.h"

#include <cmath>
#include <numbers>

namespace cup::core::fit {

const char* parameterName(int index) {
    static constexpr const char* kNames[kParamCount] = {
        "delta_omega",     "phase",           "envelope_centre", "pulse_width",
        "amplitude1",      "beam_radius1",    "amplitude2",      "beam_radius2",
        "centre_x",        "centre_y",        "arm_offset_x",    "arm_offset_y",
        "ellipticity_cos", "ellipticity_sin", "background",      "blur_sigma"};
    return kNames[index];
}

ParamVector toInternal(const LightSpringModelParameters& p, const ModelContext& context) {
    const double dt = context.frameInterval;
    ParamVector v{};
    v[kBeat] = p.deltaOmega * dt;
    v[kCentreT] = p.envelopeCentre / dt;
    // cos(Φ − δω t − φ) with t = (u + c)·Δt_f: the phase at the envelope peak is φ + q c.
    v[kPhase] = p.phase + v[kBeat] * v[kCentreT];
    v[kWidth] = p.pulseWidth / dt;
    v[kAmplitude1] = p.amplitude1;
    v[kRadius1] = p.beamRadius1;
    v[kAmplitude2] = p.amplitude2;
    v[kRadius2] = p.beamRadius2;
    v[kCentreX] = p.centreX;
    v[kCentreY] = p.centreY;
    v[kOffsetX] = p.armOffsetX;
    v[kOffsetY] = p.armOffsetY;
    v[kEllipCos] = p.ellipticity * std::cos(2 * p.ellipticityAxis);
    v[kEllipSin] = p.ellipticity * std::sin(2 * p.ellipticityAxis);
    v[kBackground] = p.background;
    v[kBlur] = p.blurSigma;
    return v;
}

LightSpringModelParameters toPublic(const ParamVector& v, const ModelContext& context) {
    const double dt = context.frameInterval;
    LightSpringModelParameters p;
    p.deltaOmega = v[kBeat] / dt;
    p.envelopeCentre = v[kCentreT] * dt;
    p.phase = std::remainder(v[kPhase] - v[kBeat] * v[kCentreT], 2 * std::numbers::pi);
    p.pulseWidth = v[kWidth] * dt;
    p.amplitude1 = v[kAmplitude1];
    p.beamRadius1 = v[kRadius1];
    p.amplitude2 = v[kAmplitude2];
    p.beamRadius2 = v[kRadius2];
    p.centreX = v[kCentreX];
    p.centreY = v[kCentreY];
    p.armOffsetX = v[kOffsetX];
    p.armOffsetY = v[kOffsetY];
    p.ellipticity = std::hypot(v[kEllipCos], v[kEllipSin]);
    p.ellipticityAxis = 0.5 * std::atan2(v[kEllipSin], v[kEllipCos]);
    p.background = v[kBackground];
    p.blurSigma = v[kBlur];
    return p;
}

double SweepAxis::timeAt(double o) const {
    // Written as o/s − centre/s so that the nominal axis gives the time the fixed sweep did.
    if (curvature == 0) return o / speed - centre / speed;
    // The root on the window's branch, in the form that does not cancel for small curvature.
    const double d = o - centre;
    return 2 * d / (speed + std::sqrt(std::max(0.0, speed * speed + 4 * curvature * d)));
}

std::size_t measurementRows(std::size_t sceneHeight, std::size_t frames, double shear) {
    return sceneHeight +
           static_cast<std::size_t>(std::llround(shear * (static_cast<double>(frames) - 1)));
}

}  // namespace cup::core::fit

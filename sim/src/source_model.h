#pragma once
// The light-spring scene (eq. 3) with what the lab adds to core's model: per-arm amplitude,
// radius and centre, an elliptical beam (each arm its own), arm 2's wavefront curvature and a
// Gaussian or sech² envelope. I(x, y, t) is written as four images whose
// weights depend on time only, so that a shot evaluates the costly spatial part once:
//   I = A1² e1² + A2² e2² + A1 A2 (2 e1 e2 cos ψ · cos c + 2 e1 e2 sin ψ · sin c),
// with e_k the arms' LG amplitudes, ψ = l1 θ1 − l2 θ2 and c = δω (t − t_p) + φ.
// Pure functions; thread-safe.

#include <array>
#include <cstddef>

#include <cup/core/cube.h>

namespace cup::sim {

struct BeamShape {
    double ellipticity = 0;  // stretch (1 + ε) along the axis, 1/(1 + ε) across it
    double axis = 0;         // rad, counter-clockwise from +x, y up
};

struct ArmGeometry {
    int charge = 0;
    double amplitude = 1;  // field amplitude against the normalised LG mode
    double radiusPx = 1;
    double centreColumn = 0;
    double centreRow = 0;
    BeamShape shape;
    // κ: an extra phase κ·(r/w)² over the arm's round frame (a curved wavefront against a flat
    // one), rad.
    double curvature = 0;
};

// The four images, each multiplied by `mask` (the imaged mask, H × W).
struct LightSpringBasis {
    core::Image arm1;     // e1²
    core::Image arm2;     // e2²
    core::Image beatCos;  // 2 e1 e2 cos ψ
    core::Image beatSin;  // 2 e1 e2 sin ψ
};

LightSpringBasis lightSpringBasis(const ArmGeometry& arm1, const ArmGeometry& arm2,
                                  const core::Image& mask);

enum class EnvelopeShape { kGaussian, kSech2 };

// The time dependence: envelopes (intensity FWHM τ, Gaussian or sech²) centred at t_p ∓ δt/2
// and the beat phase.
struct PulseTiming {
    double tau = 40e-12;     // s
    double pulseCentre = 0;  // t_p, s
    double delay = 0;        // δt (true), s
    double beat = 0;         // δω, rad/s
    double phase = 0;        // φ at t_p, rad
    EnvelopeShape envelope = EnvelopeShape::kGaussian;

    // Weights of arm1, arm2, beatCos, beatSin at time t.
    std::array<double, 4> weights(double t) const;
};

}  // namespace cup::sim

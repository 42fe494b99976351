#pragma once
// The sweep fit (PHYSICS.md; paper eqs. 4–6): across a sweep of the delay δt the measured
// angular velocity follows a straight line Ω = slope · (δt − time_zero), with slope = C/(l1 − l2).
// A weighted least-squares line gives the interferometer's time zero (where the pattern stands
// still), the chirp C and, through eq. 5 with the configured chirped width τ, the
// transform-limited width τ0.
//
// Units are those of the API (fs, ps, °/ps) because a sweep's points arrive in them and its
// report leaves in them; the conversions are done once, inside, through units.h.
// Pure function and value types; thread-safe.
//
// Weights: 1/stderr² when every point has a positive, finite standard error; the standard
// errors of the result are then the covariance's (chi² not folded in; reducedChi2 says
// whether the stated errors fit the scatter). When any point's stderr is zero or missing
// (NaN), the fit is unweighted and the covariance is scaled by the residual variance
// (reducedChi2 then is that variance in (°/ps)²; with 3 points it rests on one degree of
// freedom).
//
// Untrusted points (a shot whose Ω the daemon did not trust, e.g. the reconstruction route's:
// biased by tens of per cent) are left out of the line, not down-weighted: their stated stderr
// is an estimate of a bias, which no weight turns into an unbiased point. `leftOut` names them
// and they keep a residual against the line of the others.
//
// Errors (invalid_params, `field` names what): fewer than 3 trusted points; every point at the same
// delay; l1 == l2; a non-finite delay or Ω; a negative or infinite stderr; tauPs not positive
// and finite; a zero slope (no time zero). A slope whose chirp cannot come from eq. 5 with the
// given τ is no error: τ0 is then what eq. 5 gives and the propagated stderr as well.

#include <cup/core/expected.h>

#include <cstddef>
#include <vector>

namespace cup::core {

struct SweepPoint {
    double delayFs;
    double omegaDegPerPs;
    double omegaStderrDegPerPs;  // 0 or NaN: unknown (the fit is then unweighted)
    bool trusted = true;         // false: left out of the fit, listed in SweepFit::leftOut
};

struct SweepFitInput {
    std::vector<SweepPoint> points;
    int l1 = 1;
    int l2 = -1;
    double tauPs = 40;  // chirped pulse intensity FWHM used to invert eq. 5
};

struct SweepFit {
    double slopeDegPerPsPerFs, slopeStderr;  // Ω = slope · (δt − time_zero)
    double timeZeroFs, timeZeroStderrFs;     // δt where Ω = 0
    double chirpRadPerPs2, chirpStderr;      // C = slope · (l1 − l2), in rad/ps²
    double tau0FsEstimate, tau0StderrFs;     // eq. 5 inverted with the configured τ
    std::vector<double> residualsDegPerPs;   // one per input point, same order (left-out too)
    double reducedChi2;                      // over the fitted points
    std::size_t points;                      // fitted (trusted) points
    std::vector<std::size_t> leftOut;        // indices into the input of the untrusted points
};

Expected<SweepFit> fitSweep(const SweepFitInput& input);  // invalid_params for < 3 points, etc.

}  // namespace cup::core

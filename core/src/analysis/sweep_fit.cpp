#include <cup/core/sweep_fit.h>
#include <cup/core/units.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numbers>
#include <string>

namespace cup::core {
namespace {

constexpr int kMaxCharge = 20;  // as validate(LightSpringSource)

std::string pointField(std::size_t i, const char* name) {
    return "points[" + std::to_string(i) + "]." + name;
}

Status validateInput(const SweepFitInput& in) {
    if (in.points.size() < 3) {
        return Error::invalidParams("points",
                                    "at least 3 sweep points (a line and one degree of freedom)",
                                    static_cast<std::int64_t>(in.points.size()));
    }
    if (std::abs(in.l1) > kMaxCharge) {
        return Error::invalidParams("l1", "a topological charge between -20 and 20",
                                    static_cast<std::int64_t>(in.l1));
    }
    if (std::abs(in.l2) > kMaxCharge) {
        return Error::invalidParams("l2", "a topological charge between -20 and 20",
                                    static_cast<std::int64_t>(in.l2));
    }
    if (in.l1 == in.l2) {
        return Error::invalidParams(
            "l2", "a charge different from l1 (equal charges make no rotation, hence no chirp)",
            static_cast<std::int64_t>(in.l2));
    }
    if (!std::isfinite(in.tauPs) || in.tauPs <= 0) {
        return Error::invalidParams("tau_ps", "a positive, finite chirped pulse width", in.tauPs);
    }
    for (std::size_t i = 0; i < in.points.size(); ++i) {
        const SweepPoint& p = in.points[i];
        if (!std::isfinite(p.delayFs)) {
            return Error::invalidParams(pointField(i, "delay_fs"), "a finite delay", p.delayFs);
        }
        if (!std::isfinite(p.omegaDegPerPs)) {
            return Error::invalidParams(pointField(i, "omega_deg_per_ps"),
                                        "a finite angular velocity", p.omegaDegPerPs);
        }
        // NaN is "not known" (the fit goes unweighted); a negative or infinite one is a bug.
        const double s = p.omegaStderrDegPerPs;
        if (!std::isnan(s) && (!std::isfinite(s) || s < 0)) {
            return Error::invalidParams(pointField(i, "omega_stderr_deg_per_ps"),
                                        "a finite standard error ≥ 0 (0 or NaN: unknown)", s);
        }
    }
    return ok();
}

// The trusted points, which the line is fitted to: at least 3, at two delays or more.
Expected<std::vector<SweepPoint>> trustedPoints(const std::vector<SweepPoint>& all) {
    std::vector<SweepPoint> used;
    for (const SweepPoint& p : all) {
        if (p.trusted) used.push_back(p);
    }
    if (used.size() < 3) {
        std::string got = std::to_string(used.size());
        got += " of ";
        got += std::to_string(all.size());
        got += " points are trusted";
        return Error::invalidParams(
            "points", "at least 3 trusted sweep points (untrusted ones are left out: take more "
                      "shots, or find why their analysis is untrusted)",
            got);
    }
    const double first = used.front().delayFs;
    bool spread = false;
    for (const SweepPoint& p : used) spread = spread || p.delayFs != first;
    if (!spread) {
        std::string got = "every trusted point at ";
        got += toString(first);
        got += " fs";
        return Error::invalidParams("points", "at least two different delays", got);
    }
    return used;
}

bool allStderrsKnown(const std::vector<SweepPoint>& points) {
    for (const SweepPoint& p : points) {
        if (!(p.omegaStderrDegPerPs > 0)) return false;  // 0 or NaN
    }
    return true;
}

}  // namespace

Expected<SweepFit> fitSweep(const SweepFitInput& input) {
    CUP_TRY(validateInput(input));
    auto trusted = trustedPoints(input.points);
    if (!trusted) return fail(std::move(trusted).error());
    const std::vector<SweepPoint>& pts = *trusted;
    const bool weighted = allStderrsKnown(pts);
    auto weight = [weighted](const SweepPoint& p) {
        return weighted ? 1.0 / (p.omegaStderrDegPerPs * p.omegaStderrDegPerPs) : 1.0;
    };

    // Fit about the weighted mean delay: the normal matrix is then diagonal (well conditioned
    // however far the sweep sits from δt = 0), and time_zero = centre − a/b. Sums in plain
    // loops: a sweep has tens of points, and Eigen's vectorised reductions of dynamic vectors
    // trip GCC 12's maybe-uninitialized warning under -march=native (AVX-512).
    double sw = 0, swx = 0, minX = pts.front().delayFs, maxX = minX, maxAbsY = 0;
    for (const SweepPoint& p : pts) {
        sw += weight(p);
        swx += weight(p) * p.delayFs;
        minX = std::min(minX, p.delayFs);
        maxX = std::max(maxX, p.delayFs);
        maxAbsY = std::max(maxAbsY, std::abs(p.omegaDegPerPs));
    }
    const double centre = swx / sw;
    Eigen::Matrix2d normal = Eigen::Matrix2d::Zero();
    Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
    for (const SweepPoint& p : pts) {
        const Eigen::Vector2d row(1.0, p.delayFs - centre);
        normal += weight(p) * row * row.transpose();
        rhs += weight(p) * p.omegaDegPerPs * row;
    }
    const Eigen::Matrix2d inverse = normal.inverse();
    const Eigen::Vector2d beta = inverse * rhs;  // (Ω at the centre, slope)
    const double a = beta(0), b = beta(1);
    // A line flat to rounding over the sweep (constant Ω) has no time zero.
    if (!std::isfinite(b) || std::abs(b) * (maxX - minX) <= 1e-12 * maxAbsY) {
        return Error::invalidParams("points",
                                    "angular velocities that change with the delay (a time zero)",
                                    std::string("a slope of ") + toString(b) + " °/ps per fs");
    }

    SweepFit fit{};
    fit.points = pts.size();
    double chi2 = 0;
    fit.residualsDegPerPs.reserve(input.points.size());
    for (std::size_t i = 0; i < input.points.size(); ++i) {
        const SweepPoint& p = input.points[i];
        const double r = p.omegaDegPerPs - (a + b * (p.delayFs - centre));
        fit.residualsDegPerPs.push_back(r);
        if (p.trusted) {
            chi2 += weight(p) * r * r;
        } else {
            fit.leftOut.push_back(i);
        }
    }
    fit.reducedChi2 = chi2 / static_cast<double>(pts.size() - 2);
    // Known stderrs: the covariance as it is (reducedChi2 tells whether they fit the scatter).
    // Unknown: the residual variance stands in for the per-point variance.
    const Eigen::Matrix2d cov = weighted ? inverse : Eigen::Matrix2d(inverse * fit.reducedChi2);

    fit.slopeDegPerPsPerFs = b;
    fit.slopeStderr = std::sqrt(cov(1, 1));
    // t0 = centre − a/b; delta method with the full covariance of (a, b).
    fit.timeZeroFs = centre - a / b;
    const Eigen::Vector2d grad(-1.0 / b, a / (b * b));
    fit.timeZeroStderrFs = std::sqrt(std::max(0.0, grad.dot(cov * grad)));

    // C = slope · (l1 − l2): °/ps per fs → rad/s² → rad/ps².
    const int dl = input.l1 - input.l2;
    const double perFs = 1.0 / units::fsToSeconds(1.0);
    const double toRadPerPs2 =
        units::radPerS2ToRadPerPs2(units::degPerPsToRadPerSecond(1.0) * perFs);
    fit.chirpRadPerPs2 = b * dl * toRadPerPs2;
    fit.chirpStderr = fit.slopeStderr * std::abs(dl) * toRadPerPs2;

    // Eq. 5 inverted: τ0 = τ / √(1 + u²), u = C τ² / (4 ln 2); dτ0/dC = −τ u (1+u²)^(−3/2) τ²/(4 ln
    // 2).
    const double tau = input.tauPs;
    const double k = tau * tau / (4.0 * std::numbers::ln2);
    const double u = fit.chirpRadPerPs2 * k;
    const double tau0Ps = tau / std::sqrt(1.0 + u * u);
    const double dTau0dC = -tau * u * k / std::pow(1.0 + u * u, 1.5);
    const double fsPerPs = units::secondsToFs(units::psToSeconds(1.0));
    fit.tau0FsEstimate = tau0Ps * fsPerPs;
    fit.tau0StderrFs = std::abs(dTau0dC) * fit.chirpStderr * fsPerPs;
    return fit;
}

}  // namespace cup::core

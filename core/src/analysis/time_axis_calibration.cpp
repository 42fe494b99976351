#include <cup/core/time_axis_calibration.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string>

#include <cup/core/units.h>

namespace cup::core {

namespace {

constexpr int kBandHalfWidth = 3;      // columns each side of the spot: > 4σ of the blur
constexpr double kSpotHalfRows = 3.5;  // the Focus spot's centroid window
constexpr double kMinSpacingRows = 3;  // closer pulses share their tails
constexpr std::size_t kMinPulses = 4;  // three coefficients and one degree of freedom
constexpr double kResidualWarnRows = 0.1;

Expected<Image> meanOf(const std::vector<Image>& images, const char* field) {
    if (images.empty()) {
        return Error::invalidParams(field, "at least one frame", std::int64_t{0});
    }
    Image mean(images[0].height(), images[0].width());
    for (const Image& image : images) {
        if (image.height() != mean.height() || image.width() != mean.width()) {
            return Error::invalidParams(field, "frames of one shape",
                                        std::to_string(image.height()) + "×" +
                                            std::to_string(image.width()));
        }
        for (std::size_t k = 0; k < image.size(); ++k) mean.data()[k] += image.data()[k];
    }
    const auto n = static_cast<float>(images.size());
    for (std::size_t k = 0; k < mean.size(); ++k) mean.data()[k] /= n;
    return mean;
}

// Rows summed over the spot's band of columns.
std::vector<double> rowProfile(const Image& image, long column) {
    std::vector<double> p(image.height(), 0.0);
    const long first = std::max(0L, column - kBandHalfWidth);
    const long last = std::min(static_cast<long>(image.width()) - 1, column + kBandHalfWidth);
    for (std::size_t i = 0; i < image.height(); ++i) {
        for (long j = first; j <= last; ++j) p[i] += image.at(i, static_cast<std::size_t>(j));
    }
    return p;
}

// The centroid of p over [x − half, x + half], rows at the ends weighted by their overlap,
// re-centred until it settles: symmetric about the answer, so a symmetric spot's truncated
// tails cancel.
double centredCentroid(const std::vector<double>& p, double x, double half) {
    for (int iteration = 0; iteration < 8; ++iteration) {
        double m0 = 0, m1 = 0;
        const auto first = static_cast<long>(std::floor(x - half - 0.5));
        const auto last = static_cast<long>(std::ceil(x + half + 0.5));
        for (long i = std::max(0L, first); i <= last && i < static_cast<long>(p.size()); ++i) {
            const double row = static_cast<double>(i);
            const double overlap = std::clamp(std::min(row + 0.5, x + half) -
                                                  std::max(row - 0.5, x - half),
                                              0.0, 1.0);
            m0 += overlap * p[static_cast<std::size_t>(i)];
            m1 += overlap * p[static_cast<std::size_t>(i)] * row;
        }
        if (!(m0 > 0)) return x;
        const double next = m1 / m0;
        if (std::abs(next - x) < 1e-9) return next;
        x = next;
    }
    return x;
}

double medianAbs(std::vector<double> values) {
    for (double& v : values) v = std::abs(v);
    std::nth_element(values.begin(), values.begin() + static_cast<long>(values.size() / 2),
                     values.end());
    return values[values.size() / 2];
}

struct Spot {
    double column = 0;
    double row = 0;
};

// The brightest 3 × 3 box of the Focus image, then centroids around it.
Expected<Spot> findSpot(const Image& focus) {
    const std::size_t h = focus.height(), w = focus.width();
    if (h < 8 || w < 8) {
        return Error::invalidParams("focus", "frames of at least 8 × 8 pixels",
                                    std::to_string(h) + "×" + std::to_string(w));
    }
    double best = -1;
    std::size_t bi = 1, bj = 1;
    for (std::size_t i = 1; i + 1 < h; ++i) {
        for (std::size_t j = 1; j + 1 < w; ++j) {
            double box = 0;
            for (std::size_t di = 0; di < 3; ++di) {
                for (std::size_t dj = 0; dj < 3; ++dj) box += focus.at(i + di - 1, j + dj - 1);
            }
            if (box > best) {
                best = box;
                bi = i;
                bj = j;
            }
        }
    }
    std::vector<double> all(focus.data(), focus.data() + focus.size());
    const double noise = 1.4826 * medianAbs(all);
    if (!(best > 30 * std::max(noise, 1e-12))) {
        return Error::invalidParams("focus", "a Focus image with a bright spot in it",
                                    std::string("no spot above the noise"));
    }
    std::vector<double> columns(w, 0.0);
    for (std::size_t i = bi > 3 ? bi - 3 : 0; i <= std::min(h - 1, bi + 3); ++i) {
        for (std::size_t j = 0; j < w; ++j) columns[j] += focus.at(i, j);
    }
    Spot spot;
    spot.column = centredCentroid(columns, static_cast<double>(bj), kSpotHalfRows);
    const std::vector<double> rows = rowProfile(focus, std::lround(spot.column));
    spot.row = centredCentroid(rows, static_cast<double>(bi), kSpotHalfRows);
    return spot;
}

// The constant spot's streak: its centroid over the rows above a quarter of its peak and a
// margin of blur beyond them.
double streakCentroid(const std::vector<double>& p) {
    const auto peak = std::max_element(p.begin(), p.end());
    const double quarter = *peak / 4;
    auto lo = peak - p.begin(), hi = lo;
    while (lo > 0 && p[static_cast<std::size_t>(lo - 1)] > quarter) --lo;
    while (hi + 1 < static_cast<long>(p.size()) && p[static_cast<std::size_t>(hi + 1)] > quarter) ++hi;
    constexpr long kMargin = 4;
    double m0 = 0, m1 = 0;
    for (long i = std::max(0L, lo - kMargin);
         i <= std::min(static_cast<long>(p.size()) - 1, hi + kMargin); ++i) {
        m0 += p[static_cast<std::size_t>(i)];
        m1 += p[static_cast<std::size_t>(i)] * static_cast<double>(i);
    }
    return m1 / m0;
}

// Peaks at least 0.6 spacings apart, above a quarter of the brightest, by row.
std::vector<double> findPulses(const std::vector<double>& p, double spacingRows) {
    const std::size_t n = p.size();
    std::vector<double> smooth(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        smooth[i] = p[i] + (i > 0 ? p[i - 1] : 0.0) + (i + 1 < n ? p[i + 1] : 0.0);
    }
    const double threshold = *std::max_element(smooth.begin(), smooth.end()) / 4;
    std::vector<std::size_t> candidates;
    for (std::size_t i = 1; i + 1 < n; ++i) {
        if (smooth[i] > threshold && smooth[i] >= smooth[i - 1] && smooth[i] > smooth[i + 1]) {
            candidates.push_back(i);
        }
    }
    std::sort(candidates.begin(), candidates.end(),
              [&](std::size_t a, std::size_t b) { return smooth[a] > smooth[b]; });
    std::vector<double> accepted;
    for (std::size_t c : candidates) {
        const double row = static_cast<double>(c);
        const bool apart = std::all_of(accepted.begin(), accepted.end(), [&](double a) {
            return std::abs(a - row) >= 0.6 * spacingRows;
        });
        if (apart) accepted.push_back(row);
    }
    std::sort(accepted.begin(), accepted.end());
    const double half = std::min(3.0, std::floor(spacingRows - 1) / 2) + 0.5;
    for (double& row : accepted) row = centredCentroid(p, row, half);
    return accepted;
}

// y = A + B k + C k², least squares, with the coefficients' covariance from the residuals.
struct Quadratic {
    std::array<double, 3> coefficient{};
    std::array<std::array<double, 3>, 3> covariance{};
    double residualSquares = 0;
    std::size_t dof = 0;
};

Quadratic fitQuadratic(const std::vector<double>& k, const std::vector<double>& y) {
    std::array<std::array<double, 3>, 3> normal{};
    std::array<double, 3> rhs{};
    for (std::size_t i = 0; i < k.size(); ++i) {
        const std::array<double, 3> x{1, k[i], k[i] * k[i]};
        for (std::size_t a = 0; a < 3; ++a) {
            rhs[a] += x[a] * y[i];
            for (std::size_t b = 0; b < 3; ++b) normal[a][b] += x[a] * x[b];
        }
    }
    // The inverse by cofactors: 3 × 3, well conditioned for a handful of pulses.
    const auto& m = normal;
    std::array<std::array<double, 3>, 3> inv{};
    inv[0][0] = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    inv[0][1] = m[0][2] * m[2][1] - m[0][1] * m[2][2];
    inv[0][2] = m[0][1] * m[1][2] - m[0][2] * m[1][1];
    inv[1][0] = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    inv[1][1] = m[0][0] * m[2][2] - m[0][2] * m[2][0];
    inv[1][2] = m[0][2] * m[1][0] - m[0][0] * m[1][2];
    inv[2][0] = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    inv[2][1] = m[0][1] * m[2][0] - m[0][0] * m[2][1];
    inv[2][2] = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    const double det = m[0][0] * inv[0][0] + m[0][1] * inv[1][0] + m[0][2] * inv[2][0];
    Quadratic q;
    for (std::size_t a = 0; a < 3; ++a) {
        for (std::size_t b = 0; b < 3; ++b) inv[a][b] /= det;
        for (std::size_t b = 0; b < 3; ++b) q.coefficient[a] += inv[a][b] * rhs[b];
    }
    for (std::size_t i = 0; i < k.size(); ++i) {
        const double r = y[i] - (q.coefficient[0] + q.coefficient[1] * k[i] +
                                 q.coefficient[2] * k[i] * k[i]);
        q.residualSquares += r * r;
    }
    q.dof = k.size() - 3;
    const double variance = q.dof > 0 ? q.residualSquares / static_cast<double>(q.dof) : 0.0;
    for (std::size_t a = 0; a < 3; ++a) {
        for (std::size_t b = 0; b < 3; ++b) q.covariance[a][b] = variance * inv[a][b];
    }
    return q;
}

struct Stats {
    double mean = 0;
    double sd = 0;  // sample standard deviation; 0 for one value
};

Stats statsOf(const std::vector<double>& v) {
    Stats s;
    s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
    if (v.size() < 2) return s;
    double ss = 0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
    return s;
}

// The stderr of a mean over shots: their scatter, but never below what the fits' own
// residuals say (a few shots can agree by chance).
double stderrOfMean(const Stats& s, double propagatedVariance, std::size_t n) {
    const double fromFits = std::sqrt(propagatedVariance / static_cast<double>(n));
    if (n < 2) return fromFits;
    return std::max(s.sd / std::sqrt(static_cast<double>(n)), fromFits);
}

}  // namespace

Expected<TimeAxisCalibration> calibrateTimeAxis(const TimeAxisCalibrationInput& in) {
    if (!(std::isfinite(in.pulseSpacing) && in.pulseSpacing > 0)) {
        return Error::invalidParams("etalon_spacing_ps", "a pulse spacing > 0",
                                    units::secondsToPs(in.pulseSpacing));
    }
    if (in.frames < 2 || !(in.frameInterval > 0) || !(in.shearPixelsPerFrame > 0)) {
        return Error::invalidParams("frames", "a nominal sweep: ≥ 2 frames, Δt_f > 0, s > 0",
                                    static_cast<std::int64_t>(in.frames));
    }
    const double spacingRows = in.shearPixelsPerFrame / in.frameInterval * in.pulseSpacing;
    if (spacingRows < kMinSpacingRows) {
        std::string got = toString(units::secondsToPs(in.pulseSpacing));
        got += " ps, ";
        got += toString(spacingRows);
        got += " rows on this sweep";
        return Error::invalidParams("etalon_spacing_ps",
                                    "an etalon whose pulses land at least 3 rows apart", got);
    }
    auto focus = meanOf(in.focus, "focus");
    if (!focus) return fail(std::move(focus).error());
    auto spot = findSpot(*focus);
    if (!spot) return fail(std::move(spot).error());
    const long band = std::lround(spot->column);
    for (const auto* set : {&in.window, &in.pulseTrains}) {
        for (const Image& image : *set) {
            if (image.width() != focus->width() || image.height() != focus->height()) {
                return Error::invalidParams(set == &in.window ? "window" : "pulse_trains",
                                            "frames of the Focus image's shape",
                                            std::to_string(image.height()) + "×" +
                                                std::to_string(image.width()));
            }
        }
    }
    if (in.window.empty() || in.pulseTrains.empty()) {
        return Error::invalidParams(in.window.empty() ? "window" : "pulse_trains",
                                    "at least one frame", std::int64_t{0});
    }

    TimeAxisCalibration out;
    out.spotColumn = spot->column;
    out.focusRow = spot->row;
    const double window = static_cast<double>(in.frames) * in.frameInterval;
    const double dt = in.pulseSpacing;

    std::vector<double> streak;
    for (const Image& image : in.window) streak.push_back(streakCentroid(rowProfile(image, band)));
    const Stats streakStats = statsOf(streak);
    out.windowCentroidRow = streakStats.mean;

    std::vector<Quadratic> fits;
    for (std::size_t s = 0; s < in.pulseTrains.size(); ++s) {
        const std::vector<double> rows = findPulses(rowProfile(in.pulseTrains[s], band), spacingRows);
        if (rows.size() < kMinPulses) {
            std::string got = "frame ";
            got += std::to_string(s);
            got += " shows ";
            got += std::to_string(rows.size());
            return Error::invalidParams(
                "pulse_trains",
                "at least 4 of the etalon's pulses inside the sweep window in every frame", got);
        }
        std::vector<double> k{0}, y{rows[0] - out.focusRow};
        for (std::size_t i = 1; i < rows.size(); ++i) {
            const double steps = std::max(1.0, std::round((rows[i] - rows[i - 1]) / spacingRows));
            k.push_back(k.back() + steps);
            y.push_back(rows[i] - out.focusRow);
        }
        fits.push_back(fitQuadratic(k, y));
        out.pulsesPerShot.push_back(rows.size());
    }

    std::vector<double> curvatures;
    double curvatureVariance = 0;
    for (const Quadratic& q : fits) {
        curvatures.push_back(q.coefficient[2] / (dt * dt));
        curvatureVariance += q.covariance[2][2] / std::pow(dt, 4);
    }
    const std::size_t n = fits.size();
    const Stats curvature = statsOf(curvatures);
    const double curvatureStderr = stderrOfMean(curvature, curvatureVariance / static_cast<double>(n), n);
    // The streak's centroid is the axis' mean over the window: centreRow + curvature·T²/12.
    const double meanSquareTime = window * window / 12;
    const double centreRow = streakStats.mean - out.focusRow - curvature.mean * meanSquareTime;

    std::vector<double> speeds;
    double speedVariance = 0;
    for (std::size_t s = 0; s < n; ++s) {
        const Quadratic& q = fits[s];
        const double b = curvatures[s];
        const double startSpeed = q.coefficient[1] / dt;  // at the first pulse
        // A − centre = (B/Δ)·t0 − b·t0²: contracts fast, as 2b·t0 ≪ B/Δ on any real sweep.
        double t0 = 0;
        for (int iteration = 0; iteration < 50; ++iteration) {
            t0 = (q.coefficient[0] - centreRow + b * t0 * t0) / startSpeed;
        }
        out.pulseOffsets.push_back(t0);
        speeds.push_back(startSpeed - 2 * b * t0);
        // a = B/Δ − 2 t0 C/Δ²
        const double gB = 1 / dt, gC = -2 * t0 / (dt * dt);
        speedVariance += gB * gB * q.covariance[1][1] + gC * gC * q.covariance[2][2] +
                         2 * gB * gC * q.covariance[1][2];
    }
    const Stats speed = statsOf(speeds);

    TimeAxis& axis = out.axis;
    axis.rowsPerSecond = speed.mean;
    axis.rowsPerSecondStderr = stderrOfMean(speed, speedVariance / static_cast<double>(n), n);
    axis.rowsPerSecondShotRms = speed.sd;
    axis.curvature = curvature.mean;
    axis.curvatureStderr = curvatureStderr;
    axis.centreRow = centreRow;
    const double streakStderr =
        in.window.size() > 1 ? streakStats.sd / std::sqrt(static_cast<double>(in.window.size()))
                             : 0.0;
    axis.centreRowStderr = std::hypot(streakStderr, curvatureStderr * meanSquareTime);
    if (in.window.size() < 2) {
        out.warnings.push_back(
            "one constant-spot frame: the streak centroid's own noise is not in "
            "centre_row_stderr (take two or more)");
    }
    out.nonlinearity = axis.nonlinearity(window);
    out.nonlinearityStderr = axis.nonlinearityStderr(window);

    double residualSquares = 0;
    std::size_t dof = 0;
    for (const Quadratic& q : fits) {
        residualSquares += q.residualSquares;
        dof += q.dof;
    }
    out.residualRmsRows = dof > 0 ? std::sqrt(residualSquares / static_cast<double>(dof)) : 0.0;
    if (out.residualRmsRows > kResidualWarnRows) {
        std::string warning = "the pulse rows depart from a quadratic sweep by ";
        warning += toString(out.residualRmsRows);
        warning += " rows rms: a higher-order nonlinearity the time axis does not model";
        out.warnings.push_back(std::move(warning));
    }
    CUP_TRY(validate(axis, window));
    return out;
}

}  // namespace cup::core

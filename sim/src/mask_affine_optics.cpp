#include "mask_affine_optics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include "parallel_policy.h"

namespace cup::sim {

namespace {

// Fine cells per scene pixel along each axis: the blur is sampled at 1/8 px (σ = 0.3 px is then
// 2.4 cells, which a sampled Gaussian renders to 0.1 % in variance); the mirror coverage of each
// cell is exact, so without blur the pixel values are exact too.
constexpr int kCellsPerPixel = 8;
constexpr int kBandRows = 16;  // scene rows per band: bounds the fine buffers for any scene size
constexpr double kBlurReachSigmas = 4.0;

struct Point {
    double x = 0;  // columns
    double y = 0;  // rows, downward
};

// A convex polygon; clipping a quadrilateral by four half-planes leaves at most 8 corners.
struct Polygon {
    std::array<Point, 12> corners{};
    std::size_t size = 0;
    void push(Point p) { corners[size++] = p; }
};

// Sutherland–Hodgman against one half-plane, coordinate `axis` (0 = x, 1 = y) ≥ or ≤ `bound`.
Polygon clip(const Polygon& in, int axis, double bound, bool keepAbove) {
    auto coord = [axis](const Point& p) { return axis == 0 ? p.x : p.y; };
    auto inside = [&](const Point& p) { return keepAbove ? coord(p) >= bound : coord(p) <= bound; };
    Polygon out;
    for (std::size_t k = 0; k < in.size; ++k) {
        const Point& a = in.corners[k];
        const Point& b = in.corners[(k + 1) % in.size];
        const bool ia = inside(a), ib = inside(b);
        if (ia) out.push(a);
        if (ia != ib) {
            const double f = (bound - coord(a)) / (coord(b) - coord(a));
            out.push({a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)});
        }
    }
    return out;
}

double area(const Polygon& p) {
    double twice = 0;
    for (std::size_t k = 0; k < p.size; ++k) {
        const Point& a = p.corners[k];
        const Point& b = p.corners[(k + 1) % p.size];
        twice += a.x * b.y - b.x * a.y;
    }
    return 0.5 * std::abs(twice);
}

// Area of the convex polygon inside the square [x0, x0 + 1] × [y0, y0 + 1].
double areaInSquare(const Polygon& p, double x0, double y0) {
    Polygon c = clip(p, 0, x0, true);
    c = clip(c, 0, x0 + 1, false);
    c = clip(c, 1, y0, true);
    c = clip(c, 1, y0 + 1, false);
    return c.size < 3 ? 0.0 : area(c);
}

// Scene point p → mirror-plane point q = c + R(−θ)(p − c − t) / m, the inverse of the forward
// map c + t + m R(θ)(q − c) (R counter-clockwise as displayed: +x turns towards −row).
struct BackProjection {
    double cx = 0, cy = 0, tx = 0, ty = 0;
    double xx = 1, xy = 0, yx = 0, yy = 1;  // R(−θ) / m in (column, row) coordinates

    BackProjection(const core::Image& mask, const MaskImaging& imaging) {
        cx = 0.5 * static_cast<double>(mask.width() - 1);
        cy = 0.5 * static_cast<double>(mask.height() - 1);
        tx = imaging.registration.x;
        ty = imaging.registration.y;
        const double c = std::cos(imaging.rotation) / imaging.magnification;
        const double s = std::sin(imaging.rotation) / imaging.magnification;
        xx = c;
        xy = -s;
        yx = s;
        yy = c;
    }
    Point operator()(double x, double y) const {
        const double dx = x - cx - tx, dy = y - cy - ty;
        return {cx + xx * dx + xy * dy, cy + yx * dx + yy * dy};
    }
    Point linear(double dx, double dy) const { return {xx * dx + xy * dy, yx * dx + yy * dy}; }
};

// The fraction of one fine cell (centred at scene point (x, y)) that on-mirrors fill.
class CellCoverage {
public:
    CellCoverage(const core::Image& mask, const MaskImaging& imaging)
        : mask_(mask), back_(mask, imaging) {
        const double h = 0.5 / kCellsPerPixel;
        const std::array<Point, 4> corners{Point{-h, -h}, Point{h, -h}, Point{h, h}, Point{-h, h}};
        for (const Point& c : corners) {
            const Point q = back_.linear(c.x, c.y);
            corners_.push(q);
            reachX_ = std::max(reachX_, std::abs(q.x));
            reachY_ = std::max(reachY_, std::abs(q.y));
        }
        cellArea_ = area(corners_);
    }

    double operator()(double x, double y) const {
        const Point q = back_(x, y);
        // Mirror (k, l) covers columns l ± 1/2, rows k ± 1/2.
        const long l0 = lround(q.x - reachX_), l1 = lround(q.x + reachX_);
        const long k0 = lround(q.y - reachY_), k1 = lround(q.y + reachY_);
        if (l0 == l1 && k0 == k1) return mirror(k0, l0);
        // Mirrors all alike over the cell's reach: no edge to clip.
        const double first = mirror(k0, l0);
        bool alike = true;
        for (long k = k0; k <= k1 && alike; ++k) {
            for (long l = l0; l <= l1 && alike; ++l) alike = mirror(k, l) == first;
        }
        if (alike) return first;
        Polygon cell;
        for (std::size_t n = 0; n < corners_.size; ++n) {
            cell.push({q.x + corners_.corners[n].x, q.y + corners_.corners[n].y});
        }
        double covered = 0;
        for (long k = k0; k <= k1; ++k) {
            for (long l = l0; l <= l1; ++l) {
                const double m = mirror(k, l);
                if (m != 0) {
                    covered += m * areaInSquare(cell, static_cast<double>(l) - 0.5,
                                                static_cast<double>(k) - 0.5);
                }
            }
        }
        return covered / cellArea_;
    }

private:
    static long lround(double v) { return static_cast<long>(std::floor(v + 0.5)); }

    double mirror(long k, long l) const {
        if (k < 0 || l < 0 || k >= static_cast<long>(mask_.height()) ||
            l >= static_cast<long>(mask_.width())) {
            return 0.0;  // beyond the pattern: off
        }
        return mask_.at(static_cast<std::size_t>(k), static_cast<std::size_t>(l));
    }

    const core::Image& mask_;
    BackProjection back_;
    Polygon corners_;
    double reachX_ = 0, reachY_ = 0, cellArea_ = 1;
};

std::vector<double> sampledGaussian(double sigmaCells) {
    if (sigmaCells <= 0) return {1.0};
    const auto radius = static_cast<long>(std::ceil(kBlurReachSigmas * sigmaCells));
    std::vector<double> taps(static_cast<std::size_t>(2 * radius + 1));
    double sum = 0;
    for (long n = -radius; n <= radius; ++n) {
        const double v = std::exp(-0.5 * static_cast<double>(n * n) / (sigmaCells * sigmaCells));
        taps[static_cast<std::size_t>(n + radius)] = v;
        sum += v;
    }
    for (double& v : taps) v /= sum;
    return taps;
}

// The blur followed by the average over a pixel's cells, as one kernel on the cells:
// box_s ∗ taps, divided by s (once per axis).
std::vector<double> blurAndAverage(const std::vector<double>& taps) {
    const std::size_t s = kCellsPerPixel;
    std::vector<double> kernel(taps.size() + s - 1, 0.0);
    for (std::size_t b = 0; b < s; ++b) {
        for (std::size_t n = 0; n < taps.size(); ++n)
            kernel[b + n] += taps[n] / static_cast<double>(s);
    }
    return kernel;
}

// One band of scene rows [i0, i1): coverage on the fine cells they and the blur's reach span,
// then blurred and averaged into pixels, one axis at a time.
void renderBand(const CellCoverage& coverage, const std::vector<double>& taps, std::size_t i0,
                std::size_t i1, core::Image& out) {
    const long s = kCellsPerPixel;
    const long reach = static_cast<long>(taps.size() / 2);
    const std::vector<double> kernel = blurAndAverage(taps);
    const auto span = static_cast<long>(kernel.size());
    const long width = static_cast<long>(out.width());
    const long rows = static_cast<long>(i1 - i0) * s + 2 * reach;
    const long columns = width * s + 2 * reach;
    const long firstRow = static_cast<long>(i0) * s - reach;  // fine index of buffer row 0
    const long firstColumn = -reach;
    auto centre = [s](long fine) { return (static_cast<double>(fine) + 0.5) / s - 0.5; };

    std::vector<double> cells(static_cast<std::size_t>(rows * columns));
    for (long r = 0; r < rows; ++r) {
        const double y = centre(firstRow + r);
        for (long c = 0; c < columns; ++c) {
            cells[static_cast<std::size_t>(r * columns + c)] = coverage(centre(firstColumn + c), y);
        }
    }
    // Pixel column J gathers buffer columns J·s … J·s + span − 1 (fine J·s − reach onwards).
    std::vector<double> across(static_cast<std::size_t>(rows * width));
    for (long r = 0; r < rows; ++r) {
        const double* line = cells.data() + r * columns;
        for (long j = 0; j < width; ++j) {
            double sum = 0;
            for (long t = 0; t < span; ++t)
                sum += kernel[static_cast<std::size_t>(t)] * line[j * s + t];
            across[static_cast<std::size_t>(r * width + j)] = sum;
        }
    }
    for (std::size_t i = i0; i < i1; ++i) {
        const long r0 = static_cast<long>(i - i0) * s;
        float* row = out.row(i);
        for (long j = 0; j < width; ++j) {
            double sum = 0;
            for (long t = 0; t < span; ++t) {
                sum += kernel[static_cast<std::size_t>(t)] *
                       across[static_cast<std::size_t>((r0 + t) * width + j)];
            }
            row[j] = static_cast<float>(sum);
        }
    }
}

}  // namespace

core::Image imageMaskAffine(const core::Image& nominal, const MaskImaging& imaging) {
    core::Image imaged(nominal.height(), nominal.width());
    const CellCoverage coverage(nominal, imaging);
    const std::vector<double> taps = sampledGaussian(imaging.blurSigmaPx * kCellsPerPixel);
    const std::size_t bands = (nominal.height() + kBandRows - 1) / kBandRows;
    const bool threaded = nominal.size() * kCellsPerPixel * kCellsPerPixel >= kMinWorkForThreads;
#pragma omp parallel for schedule(dynamic) if (threaded)
    for (std::size_t b = 0; b < bands; ++b) {
        const std::size_t i0 = b * kBandRows;
        renderBand(coverage, taps, i0, std::min(nominal.height(), i0 + kBandRows), imaged);
    }
    return imaged;
}

}  // namespace cup::sim

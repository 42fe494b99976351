#include "gain_map.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "random_stream.h"

namespace cup::sim {

namespace {

constexpr double kCorrelationPerWidth = 1.0 / 8.0;
constexpr double kKernelSigmas = 3.0;

std::vector<double> gaussianTaps(double sigma, std::size_t radius) {
    std::vector<double> taps(2 * radius + 1);
    for (std::size_t k = 0; k < taps.size(); ++k) {
        const double d = static_cast<double>(k) - static_cast<double>(radius);
        taps[k] = std::exp(-d * d / (2 * sigma * sigma));
    }
    return taps;
}

}  // namespace

double gainMapCorrelationLength(std::size_t columns) {
    return kCorrelationPerWidth * static_cast<double>(columns);
}

core::Image makeGainMap(std::size_t rows, std::size_t columns, double sigma, std::uint64_t seed) {
    if (sigma <= 0 || rows == 0 || columns == 0) return {};
    // White noise blurred by a Gaussian of width s has autocorrelation exp(−d²/(4 s²)): s = ℓ/2.
    // The noise covers the sensor and a margin of the kernel's reach, so the field is as smooth
    // and as strong at the edges as in the middle.
    const double s = std::max(gainMapCorrelationLength(columns) / 2.0, 0.5);
    const auto radius = static_cast<std::size_t>(std::ceil(kKernelSigmas * s));
    const std::vector<double> taps = gaussianTaps(s, radius);
    const std::size_t paddedRows = rows + 2 * radius, paddedColumns = columns + 2 * radius;
    std::vector<double> white(paddedRows * paddedColumns);
    for (std::size_t i = 0; i < paddedRows; ++i) {
        RandomStream random(seed, RandomPurpose::kGainMap, 0, i);
        for (std::size_t j = 0; j < paddedColumns; ++j) white[i * paddedColumns + j] = random.normal();
    }
    // Along rows, then along columns, keeping only what the sensor covers.
    std::vector<double> alongRows(paddedRows * columns, 0.0);
    for (std::size_t i = 0; i < paddedRows; ++i) {
        for (std::size_t j = 0; j < columns; ++j) {
            double sum = 0;
            for (std::size_t k = 0; k < taps.size(); ++k) sum += taps[k] * white[i * paddedColumns + j + k];
            alongRows[i * columns + j] = sum;
        }
    }
    std::vector<double> field(rows * columns, 0.0);
    for (std::size_t i = 0; i < rows; ++i) {
        for (std::size_t k = 0; k < taps.size(); ++k) {
            const double t = taps[k];
            const double* src = alongRows.data() + (i + k) * columns;
            double* dst = field.data() + i * columns;
            for (std::size_t j = 0; j < columns; ++j) dst[j] += t * src[j];
        }
    }
    double mean = 0;
    for (double v : field) mean += v;
    mean /= static_cast<double>(field.size());
    double power = 0;
    for (double v : field) power += (v - mean) * (v - mean);
    const double rms = std::sqrt(power / static_cast<double>(field.size()));
    core::Image map(rows, columns);
    for (std::size_t k = 0; k < field.size(); ++k) {
        const double n = rms > 0 ? (field[k] - mean) / rms : 0.0;
        map.data()[k] = static_cast<float>(std::max(0.0, 1.0 + sigma * n));
    }
    return map;
}

}  // namespace cup::sim

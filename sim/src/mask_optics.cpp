#include "mask_optics.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

#include "mask_affine_optics.h"

namespace cup::sim {

namespace {

// Second antiderivative of a unit Gaussian of width σ: Ψ'' = g_σ. With σ = 0, the ramp.
double gaussianRamp(double x, double sigma) {
    if (sigma <= 0) return std::max(x, 0.0);
    const double z = x / sigma;
    const double cdf = 0.5 * std::erfc(-z / std::numbers::sqrt2);
    const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * std::numbers::pi);
    return x * cdf + sigma * pdf;
}

// Mirror square ⊗ pixel square = a triangle of half-width 1; blurred by g_σ it is the second
// difference of Ψ.
double mirrorSeenByPixel(double u, double sigma) {
    return gaussianRamp(u + 1, sigma) - 2 * gaussianRamp(u, sigma) + gaussianRamp(u - 1, sigma);
}

// Taps w_n = k(n − shift) for n in [first, first + size): imaged(i) = Σ_n w_n M(i − n).
struct Taps {
    long first = 0;
    std::vector<double> weights;
};

Taps tapsFor(double shift, double sigma) {
    const double reach = 1.0 + 6.0 * sigma;
    Taps taps;
    taps.first = static_cast<long>(std::floor(shift - reach));
    const auto last = static_cast<long>(std::ceil(shift + reach));
    for (long n = taps.first; n <= last; ++n) {
        taps.weights.push_back(mirrorSeenByPixel(static_cast<double>(n) - shift, sigma));
    }
    return taps;
}

// One separable pass: out(i) = Σ_n w_n in(i − n) along a line of `length` samples, `stride`
// apart; samples beyond the line are off mirrors.
void convolveLine(const float* in, float* out, std::size_t length, std::size_t stride,
                  const Taps& taps) {
    const auto n = static_cast<long>(length);
    for (long i = 0; i < n; ++i) {
        double sum = 0;
        for (std::size_t t = 0; t < taps.weights.size(); ++t) {
            const long source = i - (taps.first + static_cast<long>(t));
            if (source < 0 || source >= n) continue;
            sum += taps.weights[t] * in[static_cast<std::size_t>(source) * stride];
        }
        out[static_cast<std::size_t>(i) * stride] = static_cast<float>(sum);
    }
}

}  // namespace

core::Image imageMask(const core::Image& nominal, double blurSigmaPx, PixelOffset registration) {
    const std::size_t h = nominal.height(), w = nominal.width();
    const Taps alongColumns = tapsFor(registration.x, blurSigmaPx);
    const Taps alongRows = tapsFor(registration.y, blurSigmaPx);
    core::Image horizontal(h, w);
    for (std::size_t i = 0; i < h; ++i) {
        convolveLine(nominal.row(i), horizontal.row(i), w, 1, alongColumns);
    }
    core::Image imaged(h, w);
    for (std::size_t j = 0; j < w; ++j) {
        convolveLine(horizontal.data() + j, imaged.data() + j, h, w, alongRows);
    }
    return imaged;
}

MaskImaging maskImagingOf(const OpticsConfig& optics) {
    return {optics.maskBlurSigmaPx, optics.maskRegistration, optics.dmdRotation,
            optics.dmdMagnification};
}

core::Image imageMask(const core::Image& nominal, const MaskImaging& imaging) {
    if (imaging.rotation == 0 && imaging.magnification == 1) {
        return imageMask(nominal, imaging.blurSigmaPx, imaging.registration);
    }
    return imageMaskAffine(nominal, imaging);
}

}  // namespace cup::sim

// The shot-noise-driven strength of pnp-ffdnet's prior (light_spring_prior.h).
#include <cup/core/light_spring_prior.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "analysis/model_fit_input.h"

namespace cup::core {

namespace {

// The bright end of the frame: high enough to sit on the petals, not on a few hot pixels.
constexpr double kBrightQuantile = 0.99;

bool positiveFinite(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

Expected<double> brightRelativeNoise(const Image& measurement, const ModelFitNoise& noise) {
    if (!positiveFinite(noise.gain) || !positiveFinite(noise.excessNoiseFactor) ||
        !std::isfinite(noise.readNoise) || noise.readNoise < 0) {
        return Error::invalidParams(
            "noise", "a positive gain and excess noise factor, read noise ≥ 0", noise.gain);
    }
    if (measurement.size() == 0) {
        return Error::invalidParams("measurement", "a frame with pixels", std::int64_t{0});
    }
    std::vector<float> values(measurement.data(), measurement.data() + measurement.size());
    const auto at = static_cast<std::ptrdiff_t>(kBrightQuantile * double(values.size() - 1));
    std::nth_element(values.begin(), values.begin() + at, values.end());
    const double bright = values[static_cast<std::size_t>(at)];
    if (!positiveFinite(bright)) {
        return Error::invalidParams(
            "measurement", "a dark-subtracted frame with light in its brightest 1 %", bright,
            "the shot's brightest 1 % of pixels hold no light (" + std::to_string(bright) +
                " ADU): check the source and the dark frame");
    }
    return std::sqrt(fit::makeNoiseModel(noise).variance(bright)) / bright;
}

double lightSpringSigmaScale(double relativeNoise) {
    constexpr double kQuiet = kQuietShotRelativeNoise;
    constexpr double kDim = kDimShotRelativeNoise;
    if (!(relativeNoise > kQuiet)) return kBrightShotSigmaScale;  // NaN too: the usual prior
    if (relativeNoise >= kDim) return kDimShotSigmaScale;
    const double t = std::log(relativeNoise / kQuiet) / std::log(kDim / kQuiet);
    return kBrightShotSigmaScale * std::pow(kDimShotSigmaScale / kBrightShotSigmaScale, t);
}

}  // namespace cup::core

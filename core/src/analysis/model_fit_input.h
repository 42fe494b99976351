#pragma once
// Checking the fit's input, and what follows from it: the model's context, the noise model,
// the start and the parameters' plausible ranges.

#include <cup/core/model_fit.h>

#include "analysis/model_fit_parameters.h"
#include "analysis/model_fit_solver.h"

namespace cup::core::fit {

// Errors name the offending value (field, expected, got).
Status validateGeometry(const ModelFitGeometry& geometry,
                        const std::optional<TimeAxis>& timeAxis = {});
Status validateSource(const LightSpringSource& source);
Status validateMask(const Image& mask);
Status validateInput(const ModelFitInput& input);

ModelContext makeContext(const LightSpringSource& source, const ModelFitGeometry& geometry,
                         std::size_t sceneHeight, std::size_t sceneWidth,
                         const std::optional<TimeAxis>& timeAxis);

// var_ADU(m) = gain·F·max(m, 0) + (gain·read)², with a floor so that a noise model without
// read noise still gives finite weights.
struct NoiseModel {
    double shot = 0.75;
    double floor = 2.25;
    double variance(double adu) const { return shot * (adu > 0 ? adu : 0.0) + floor; }
    double weight(double adu) const;  // 1/√variance
};
NoiseModel makeNoiseModel(const ModelFitNoise& noise);

bool isSaturated(const ModelFitOptions& options, double adu);

struct StartGuess {
    ParamVector params{};
    bool lightFound = false;  // some light stands out of the noise
};

// The start: the caller's values where given, the frame's moments elsewhere; amplitudes 1 and
// δω, phase and background for the scan to fill in.
StartGuess initialGuess(const ModelFitInput& in, const ModelContext& context,
                        const NoiseModel& noise);

// Which parameters are fitted, and the ranges a light spring on this sensor can have.
ParameterLimits makeLimits(const ParamVector& start, const ModelContext& context,
                           const ModelFitOptions& options);

}  // namespace cup::core::fit

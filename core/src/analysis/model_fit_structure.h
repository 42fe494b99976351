#pragma once
// What χ² alone misses: the reduced χ² over the signal region averages a model error over
// thousands of pixels, so a smooth misfit worth a few per cent of Ω can leave it at 1.06. Two
// checks look at the residual's *shape* instead of its size:
// - the light-free pixels outside the fit's region, fitted with a plane: stray light makes a
//   gradient there that a constant background cannot follow (the fit then takes it out and
//   fits again, see fitLightSpring);
// - the normalised residual over the signal region summed in blocks of a few pixels: white
//   noise stays white (block χ² ≈ pixel χ²), while anything the model lacks — a gain map
//   across the sensor, a beam shape or wavefront the model does not have — adds up coherently
//   inside a block. Its size at the sensor's scale (gain map, fixed on the sensor) against the
//   petals' scale (beam shape, wavefront) names the likely cause.

#include <cup/core/model_fit.h>

#include <string>
#include <vector>

#include "analysis/model_fit_forward.h"
#include "analysis/model_fit_input.h"

namespace cup::core::fit {

struct BackgroundPlane {
    double slopeColumns = 0;  // ADU per column
    double slopeRows = 0;     // ADU per row (downward)
    double offset = 0;        // ADU at the frame's centre
    double significance = 0;  // |gradient| / its standard error
    double riseAcrossFrame = 0;  // ADU from one corner to the opposite one
    double noise = 0;            // ADU rms about the plane
    std::size_t pixels = 0;
    // Worth taking out: well determined and large enough to move the fit.
    bool significant() const;
};

// The plane through the measurement's pixels outside `region` (unsaturated).
BackgroundPlane outsidePlane(const ModelFitInput& in, const Region& region);

// The measurement with the plane's gradient removed (its offset is the fit's background).
Image withoutGradient(const Image& measurement, const BackgroundPlane& plane);

struct ResidualStructure {
    // Σ over blocks of (Σ r)² / n against Σ r² / n, over the signal region's pixels, r the
    // weighted residual: ≈ 1 for white noise (standard deviation √(2 / blocks)).
    double fineExcess = 1;    // blocks of kFineBlock px
    double coarseExcess = 1;  // blocks of kCoarseBlock px
    std::size_t fineBlocks = 0;
    std::size_t coarseBlocks = 0;
    // The coarse excess once an additive plane (fitted to the residual, weighted) is taken
    // out: near 1 when the structure is a background gradient under the light.
    double coarseExcessWithoutPlane = 1;
};

// `weighted` and `model` over `region` (row-major), as measureFit leaves them, with the
// weights of `noise` at the model.
ResidualStructure residualStructure(const Region& region, const std::vector<double>& weighted,
                                    const std::vector<double>& model, double background,
                                    double signalPeak, const NoiseModel& noise);

// Adds the warnings and withdraws the trust where the residual has structure.
void judgeStructure(const ResidualStructure& structure, ModelFitResult& result);

}  // namespace cup::core::fit

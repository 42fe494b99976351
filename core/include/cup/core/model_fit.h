#pragma once
// The model-fit route to Ω (PHYSICS.md, "Two routes to Ω, and why cupd reports the second"):
// the parametric light-spring model, pushed through the CUP forward model with continuous-sweep
// sub-frame integration and a sensor blur after the sweep, is fitted by weighted nonlinear least
// squares straight to the dark-subtracted raw frame. Unlike angles measured on reconstructed
// frames, this is unbiased, and its covariance gives Ω a standard error.
//
// The model, in the conventions of lightspring.h (rows grow downward, y = −(row − centre),
// frame k's mid time (k − (B − 1)/2)·Δt_f, t measured from the window centre):
//   arm a ∈ {1, 2} sits at (centre ∓ armOffset/2); at the arm's position p (y up), stretched by
//   the ellipticity, p' = R(axis)·diag(1/(1+ε), 1/(1−ε))·R(−axis)·p, its field is
//   U_a = A_a (√2 |p'|/w_a)^|l_a| exp(−|p'|²/w_a²) exp(i l_a θ'), θ' = atan2(p'_y, p'_x);
//   envelopes g_a(t) = exp(−2 ln2 (t − t_c ± δt/2)²/τ²) (arm 1 leads by δt = δω/C, modelled only
//   when the source's τ0 is known), and the scene is
//   I = g1² |U1|² + g2² |U2|² + 2 g1 g2 Re(U1 Ū2 exp(−i(δω t + φ))),
//   so that φ is the petal phase at t = 0 and Ω = δω/(l1 − l2) (> 0 counter-clockwise, y up).
//   The measurement is y(r, j) = b + G_σ ∗ ∫_window M·I(t) shifted down by row(t) rows of the
//   time axis (time_axis.h; nominally s·(t/Δt_f + (B−1)/2)) over the window |t| < BΔt_f/2
//   (linear interpolation between rows: the exact overlap of pixel boxes), per unit frame
//   time, with G_σ a sampled, normalised 2-D Gaussian (σ in pixels) applied after the sweep.
//
// Thread-safety: pure functions of their arguments; reentrant. fitLightSpring uses up to
// `options.threads` threads inside (OpenMP and Ceres), and starts none that outlive the call.

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/lightspring.h>
#include <cup/core/time_axis.h>

#include <chrono>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cup::core {

// How the streak camera maps time onto the sensor. The sweep runs along rows, downward.
struct ModelFitGeometry {
    std::size_t frames = 32;         // B
    double shearPixelsPerFrame = 1;  // s > 0; the measurement has H + round(s(B − 1)) rows
    double frameInterval = 2e-12;    // Δt_f, s
};

// The sensor's noise, for the weights: var_ADU = gain·F·max(model_ADU, 0) + (gain·read)².
struct ModelFitNoise {
    double gain = 0.5;               // ADU per photoelectron
    double excessNoiseFactor = 1.5;  // F: MCP variance / mean of the amplified signal
    double readNoise = 3.0;          // electrons rms
};

// Where the fit starts. Every field is optional: what is missing is estimated from the frame
// (moments for the centre and radius, a scan over δω with the linear parameters solved exactly
// for the speed and phase), and a given δω is only one candidate beside that scan's minima.
struct ModelFitStart {
    std::optional<double> omega;  // rad/s
    // Petal phase at t = 0, rad. Accepted for symmetry with the reconstruction route's output
    // but not needed: the scan solves the phase exactly at every δω, which beats any guess.
    std::optional<double> phase;
    std::optional<double> centreX;         // column of the beam centre
    std::optional<double> centreY;         // row of the beam centre
    std::optional<double> beamRadius;      // pixels
    std::optional<double> blurSigma;       // pixels: the calibrated sensor PSF's σ
    std::optional<double> envelopeCentre;  // s from the window centre
};

struct ModelFitOptions {
    bool fitPulseWidth = true;  // false: τ held at the source's value
    bool fitBlur = true;        // false: σ held at start.blurSigma (or 0.6 px)
    int maxIterations = 50;     // per Ceres solve
    int threads = 2;
    // χ²(ROI) above this: the model does not describe the frame (PHYSICS.md: ≈ 1.1).
    double chi2Threshold = 1.1;
    // > 0: pixels at or above this (dark-subtracted ADU) are saturated and left out.
    double saturationAdu = 0;
    bool predictMeasurement = true;  // fill ModelFitResult::model
    // A gradient in the light-free pixels (stray light) is fitted with a plane, taken out of
    // the frame and the fit repeated; false: left in (and then the residual checks see it).
    bool removeBackgroundGradient = true;
    // A shot's timeout_s: each Ceres solve stops when it passes (the caller checks it after).
    std::optional<std::chrono::steady_clock::time_point> deadline;
};

// The pulse's intensity envelope: a Gaussian (the chirped pulse of PHYSICS.md) or sech²
// (a soliton-like oscillator's), of the same FWHM τ. Which one is the lab's config, not the fit's.
enum class PulseEnvelopeShape { kGaussian, kSech2 };

struct ModelFitInput {
    Image measurement;  // dark-subtracted raw frame, ADU, (H + round(s(B − 1))) × W
    Image mask;         // H × W: the calibrated (PSF-deconvolved) mask, or the nominal one
    ModelFitGeometry geometry;
    // The calibrated time axis (calibrate.sweep); unset: the nominal one from s and Δt_f.
    std::optional<TimeAxis> timeAxis;
    LightSpringSource source;  // l1, l2, τ (start, or fixed); τ0 > 0 only adds the ±δt/2 offset
    ModelFitNoise noise;
    PulseEnvelopeShape envelope = PulseEnvelopeShape::kGaussian;
    ModelFitStart start;
    ModelFitOptions options;
};

// The model's parameters, SI and pixels (see the model above).
struct LightSpringModelParameters {
    double deltaOmega = 0;       // δω, rad/s
    double phase = 0;            // φ, rad
    double envelopeCentre = 0;   // t_c, s from the window centre
    double pulseWidth = 40e-12;  // τ, intensity FWHM, s
    double amplitude1 = 1;       // A1 (field; intensity scales as A²)
    double beamRadius1 = 10;     // w1, px
    double amplitude2 = 1;
    double beamRadius2 = 10;
    double centreX = 0;          // column of the midpoint between the arms
    double centreY = 0;          // row
    double armOffsetX = 0;       // arm 2 minus arm 1, px, x right
    double armOffsetY = 0;       // px, y up
    double ellipticity = 0;      // ε: semi-axes w(1 ± ε)
    double ellipticityAxis = 0;  // rad from x toward y (y up), of the w(1 + ε) axis
    double background = 0;       // ADU
    double blurSigma = 0.6;      // px
};

struct FittedParameter {
    std::string name;  // snake_case; SI or pixels (see LightSpringModelParameters)
    double value = 0;
    double standardError = 0;  // NaN when the frame does not determine it; 0 when held fixed
    bool outOfRange = false;   // outside the range a light spring on this sensor can have
};

struct ModelFitResult {
    double omega = 0;               // Ω, rad/s, > 0 counter-clockwise (y up)
    double omegaStandardError = 0;  // rad/s, covariance scaled by the fit's reduced χ²
    LightSpringModelParameters fitted;
    // Every fitted parameter with its standard error, plus the derived ones (omega, ellipticity
    // and its axis); names: delta_omega, phase, envelope_centre, pulse_width, amplitude1,
    // beam_radius1, amplitude2, beam_radius2, centre_x, centre_y, arm_offset_x, arm_offset_y,
    // ellipticity_cos, ellipticity_sin (ε cos 2·axis, ε sin 2·axis: the fitted pair),
    // background, blur_sigma, omega, ellipticity, ellipticity_axis.
    std::vector<FittedParameter> parameters;
    double reducedChi2Roi = 0;  // over the signal region: model − background > 5 % of its peak
    double reducedChi2All = 0;  // over every pixel of the measurement
    std::size_t roiPixels = 0;
    std::size_t fitPixels = 0;  // residuals in the fit (the signal's box plus margins)
    int iterations = 0;         // Ceres iterations, all stages and candidates together
    bool converged = false;
    std::string termination;  // how the last solve ended, in Ceres' words
    double seconds = 0;       // wall time of the whole fit
    std::vector<std::string> warnings;
    // False when the fit failed or did not converge, χ²(ROI) > chi2Threshold, the residual
    // has structure that noise does not explain (model_fit_structure.h), no petal pattern
    // was found, a parameter left its plausible range, Ω is aliased or its error is
    // undetermined: then Ω must not be reported as measured.
    bool trusted = false;
    Image model;  // the predicted measurement (ADU, shape of the input) if asked for

    const FittedParameter* parameter(std::string_view name) const;
};

// Fits the light-spring model to one frame. Bad input (shapes, non-finite values, l1 = l2, an
// empty mask, …) is an Error naming the value; a frame the model does not describe is a result
// with trusted == false and warnings that say why.
// With |l1| = |l2| the two arms are interchangeable but for the ±δt/2 offset of their
// envelopes: on a noisy frame which arm is "1" is not determined, and the per-arm amplitudes,
// radii and the offset's sign may come back swapped (Ω is unaffected).
Expected<ModelFitResult> fitLightSpring(const ModelFitInput& input);

// The fit's forward model on its own: the measurement the parameters predict (ADU), of
// (H + round(s(B − 1))) × W for an H × W mask. For tests and pictures.
Expected<Image> predictLightSpringMeasurement(const LightSpringModelParameters& parameters,
                                              const Image& mask, const ModelFitGeometry& geometry,
                                              const LightSpringSource& source,
                                              const std::optional<TimeAxis>& timeAxis = {});

}  // namespace cup::core

#pragma once
// The simulated lab's physical truth as knobs (PHYSICS.md, "The simulated lab's default world").
// Every effect that makes the world more real than core's model has a knob here; `ideal`
// switches all of them off at once so that unit tests can hold the world against core.
// Plain value types; thread-safe as values.
//
// Internally SI (seconds, radians); lengths on the scene and sensor are in pixels. Pixel
// offsets are image coordinates: x along columns (to the right), y along rows (DOWNWARD), the
// way a frame is stored. Angles of the beam (ellipticity axis, petal phase) are in the
// physics frame, y UP (PHYSICS.md).
//
// Names the daemon's config uses (keys of the `world` object in config/sim.json; parsing
// lives in the daemon). Default → value under "ideal": true ("—" = left as configured).
//
// | key                         | field                                 | default      | ideal |
// |-----------------------------|---------------------------------------|--------------|-------|
// | ideal                       | ideal                                 | false        |       |
// | seed                        | seed                                  | 1            | —     |
// | height, width               | geometry.height/width (scene pixels)  | 256, 256     | —     |
// | frames                      | geometry.frames (B)                   | 32           | —     |
// | frame_interval_ps           | geometry.frameInterval (*)            | 2            | —     |
// | shear_px_per_frame          | geometry.shearPixelsPerFrame (rows)   | 1            | —     |
// | l1, l2                      | source.l1/l2                          | 1, -1        | —     |
// | tau_ps, tau0_fs             | source.tau/tau0                       | 40, 48       | —     |
// | beam_radius_px              | source.beamRadiusPx (0 → core default)| 0            | —     |
// | arm2_amplitude_ratio        | source.arm2AmplitudeRatio (field)     | 0.85         | 1     |
// | arm2_radius_ratio           | source.arm2RadiusRatio                | 1.08         | 1     |
// | arm2_offset_px [x, y]       | source.arm2Offset (from arm 1)        | [0.3, 0]     | [0,0] |
// | beam_centre_offset_px [x, y]| source.beamCentreOffset (arm 1 centre | [3.2, -1.7]  | [0,0] |
// |                             |   from the image centre)              |              |       |
// | ellipticity                 | source.ellipticity (ε, see below)     | 0            | 0     |
// | ellipticity_axis_deg        | source.ellipticityAxis (if not random)| 0            | —     |
// | random_ellipticity_axis     | source.randomEllipticityAxis          | true         | false |
// | petal_phase_deg             | source.petalPhase (if not random)     | 0            | 0     |
// | random_petal_phase          | source.randomPetalPhase               | true         | false |
// | trigger_jitter_ps           | source.triggerJitter (± half-width)   | 3            | 0     |
// | delay_zero_offset_fs        | interferometer.delayZeroOffset        | 0            | —     |
// | sensor_blur_sigma_px        | optics.sensorBlurSigmaPx              | 0.6          | 0     |
// | mask_blur_sigma_px          | optics.maskBlurSigmaPx                | 0.3          | 0     |
// | mask_registration_px [x, y] | optics.maskRegistration               | [0.2, -0.15] | [0,0] |
// | dmd_rotation_deg            | optics.dmdRotation (see below)        | 0            | 0     |
// | dmd_magnification           | optics.dmdMagnification               | 1            | 1     |
// | peak_photoelectrons         | sensor.peakPhotoelectrons             | 2000         | —     |
// | uniform_photoelectrons      | sensor.uniformPhotoelectrons          | 20000        | —     |
// | point_photoelectrons        | sensor.pointPhotoelectrons            | 100000       | —     |
// | photon_noise                | sensor.photonNoise (Poisson + MCP)    | true         | false |
// | excess_noise_factor         | sensor.excessNoiseFactor (F ≥ 1)      | 1.5          | 1     |
// | read_noise_e                | sensor.readNoiseE                     | 3            | 0     |
// | dark_offset_adu             | sensor.darkOffsetAdu                  | 100          | 0     |
// | fixed_pattern_rms_adu       | sensor.fixedPatternRmsAdu             | 2            | 0     |
// | gain_adu_per_e              | sensor.gainAduPerE                    | 0.5          | 1     |
// | sweep_substeps              | sweep.substepsPerFrame                | 8            | 1     |
// | mcp_gain_reference          | sweep.mcpGainReference                | 40           | —     |
// | mcp_gain_steps_per_decade   | sweep.mcpGainStepsPerDecade           | 20           | —     |
// | sweep_speed_error           | sweep.speedError (e, relative)        | 0            | 0     |
// | sweep_nonlinearity          | sweep.nonlinearity (η)                | 0            | 0     |
// | sweep_jitter_rel            | sweep.jitterRel (rms of e per shot)   | 0            | 0     |
// | focus_row_offset_px         | sweep.focusRowOffsetPx (rows, down)   | 0            | 0     |
// What real instruments add beyond core's model (PHYSICS.md, "Beyond the default world"); off
// by default, and off under "ideal":
// | arm_ellipticity [ε1, ε2]    | source.armEllipticity (replaces       | [0, 0]       | [0,0] |
// |                             |   `ellipticity` per arm, see below)   |              |       |
// | wavefront_curvature_rad     | source.wavefrontCurvature (κ)         | 0            | 0     |
// | envelope                    | source.envelope: gaussian | sech2     | gaussian     | —     |
// | background_gradient         | optics.backgroundGradient (g)         | 0            | 0     |
// | mcp_gain_nonuniformity      | sensor.mcpGainNonuniformity (σ)       | 0            | 0     |
//
// (*) The default streak time range is frames × frame_interval_ps; the streak unit's
//     `Time Range` then sets the frame interval (streak_settings.h).
// Sweep errors (PHYSICS.md, "Beyond the default world"): with t from the window's centre,
// T = B Δt_f, v = s/Δt_f and R = v(1 + e)T, light at t lands r(t) = v(1 + e)t + η(R/2)(2t/T)²
// rows below the window centre's row, which itself lies focus_row_offset_px rows below the
// nominal s(B − 1)/2 under the row Focus mode puts the same scene row on. e is drawn per shot,
// Gaussian with rms sweep_jitter_rel about sweep_speed_error. None of them reaches the daemon.
//
// Photometry (all in photoelectrons at the photocathode, i.e. before the MCP multiplier; at
// the reference MCP gain the multiplier is 1, so they are also the electrons the sensor sees):
// - peak_photoelectrons: the expected count in the brightest sensor pixel of the noise-free
//   Operate-mode image of THIS light-spring shot (after mask, sweep and sensor blur). Each shot
//   is scaled to it, as a fixed photon budget per shot would be; a Focus-mode light-spring shot
//   keeps the scale its Operate-mode twin would have had (so it is brighter, as in the lab).
// - uniform_photoelectrons: a flat lamp; the count per scene pixel through a fully open mirror
//   over the exposure (Focus mode) or over the whole sweep window (Operate mode), before blur.
// - point_photoelectrons: the total count of the point source, over the same span.
// Ellipticity: the round beam is stretched by (1 + ε) along the axis and compressed by
// 1/(1 + ε) across it (area kept), amplitude and phase alike; the axis is measured
// counter-clockwise from +x with y up.
// DMD image (PHYSICS.md, "Beyond the default world"): the pattern as seen on the scene grid is
// rotated by dmd_rotation_deg (counter-clockwise as displayed, rows downward) and scaled by
// dmd_magnification (scene pixels per mirror) about the mask's centre, then shifted by
// mask_registration_px: mirror-plane point q lands at c + t + m R(θ) (q − c).
// Per-arm ellipticity: with arm_ellipticity ≠ [0, 0] arm k is stretched by its own ε_k (and
// `ellipticity` must be 0); arm 1's axis is the common one, arm 2's its own, drawn per shot as
// the common one is (or ellipticity_axis_deg for both when not random).
// Wavefront curvature: arm 2's field carries an extra phase κ·(r/w2)² (r from arm 2's centre in
// its round frame, w2 its radius) against arm 1, so the petals wind into spirals: at radius r
// they sit κ(r/w2)²/(l1 − l2) further counter-clockwise (y up).
// Envelope: the field envelope is exp(−2 ln2 t²/τ²) (gaussian) or sech(t/T0) with
// T0 = τ / (2 ln(1 + √2)) (sech2): the same intensity FWHM τ.
// Background gradient: stray laser light on the photocathode during a light-spring shot, a
// plane rising from 0 to g × peak_photoelectrons across the sensor along a direction drawn per
// shot (ShotTruth::gradientDirection, counter-clockwise from +x, y up).
// MCP gain nonuniformity: everything the photocathode sends on is multiplied by 1 + σ·n(x, y),
// n a smooth Gaussian random field over the sensor (zero mean, unit rms over its pixels,
// autocorrelation exp(−d²/ℓ²) with ℓ = W/8), fixed by the world's seed; 1 + σ·n is clipped at 0.
// Noise: n ~ Poisson(λ), MCP output ~ Gamma(n/(F−1), F−1) (mean n, variance F·λ overall),
// times the MCP multiplier, plus Gaussian read noise (e⁻), times the gain, plus the dark offset
// and its fixed pattern, rounded and clipped to 0..65535. Under `ideal` the frame is the
// expected image rounded to ADU (gain 1 ADU/e⁻, no offset); uint16 still clips at 65535, so use
// Shot::expectedElectrons for exact values.

#include <array>
#include <cstddef>
#include <cstdint>

#include <cup/core/expected.h>

namespace cup::sim {

struct PixelOffset {
    double x = 0;  // columns, to the right
    double y = 0;  // rows, downward
};

struct WorldGeometry {
    std::size_t height = 256;
    std::size_t width = 256;
    std::size_t frames = 32;
    double frameInterval = 2e-12;    // s
    double shearPixelsPerFrame = 1;  // along rows; the sensor has H + ⌈s(B−1)⌉ rows
};

enum class PulseEnvelope { kGaussian, kSech2 };

struct SourceConfig {
    int l1 = 1;
    int l2 = -1;
    double tau = 40e-12;      // s, chirped intensity FWHM
    double tau0 = 48e-15;     // s, transform-limited FWHM
    double beamRadiusPx = 0;  // arm 1's radius; 0 → core::defaultBeamRadius(min(H, W), l1, l2)
    double arm2AmplitudeRatio = 0.85;  // field amplitude of arm 2 against arm 1
    double arm2RadiusRatio = 1.08;
    PixelOffset arm2Offset{0.3, 0.0};         // arm 2's centre relative to arm 1's
    PixelOffset beamCentreOffset{3.2, -1.7};  // arm 1's centre relative to the image centre
    double ellipticity = 0;
    double ellipticityAxis = 0;  // rad, used when randomEllipticityAxis is false
    bool randomEllipticityAxis = true;
    double petalPhase = 0;  // rad, at the pulse peak; used when randomPetalPhase is false
    bool randomPetalPhase = true;
    double triggerJitter = 3e-12;  // s: pulse peak uniform in ± this around the window centre
    std::array<double, 2> armEllipticity{0, 0};  // [ε1, ε2]; [0, 0]: `ellipticity` for both
    double wavefrontCurvature = 0;               // κ, rad: arm 2's extra phase at r = w2
    PulseEnvelope envelope = PulseEnvelope::kGaussian;

    bool perArmEllipticity() const { return armEllipticity[0] != 0 || armEllipticity[1] != 0; }
};

struct InterferometerConfig {
    // Where the interferometer's true zero lies on the commanded scale (the stage's zero is off
    // by this much): true δt = commanded δt − this, so a sweep finds Ω = 0 at commanded δt =
    // this, which is what API.md's sweep fit calls time_zero_fs.
    double delayZeroOffset = 0;  // s
};

struct OpticsConfig {
    double sensorBlurSigmaPx = 0.6;            // Gaussian on the sensor, after the sweep
    double maskBlurSigmaPx = 0.3;              // Gaussian on the DMD's image on the scene grid
    PixelOffset maskRegistration{0.2, -0.15};  // the imaged mask against the nominal one
    double dmdRotation = 0;                    // rad, counter-clockwise as displayed
    double dmdMagnification = 1;               // scene pixels per mirror
    double backgroundGradient = 0;  // g: stray light, a ramp of g × the peak across the sensor
};

struct SensorConfig {
    double peakPhotoelectrons = 2000;
    double uniformPhotoelectrons = 20000;
    double pointPhotoelectrons = 100000;
    bool photonNoise = true;  // Poisson and MCP excess noise
    double excessNoiseFactor = 1.5;
    double readNoiseE = 3;
    double darkOffsetAdu = 100;
    double fixedPatternRmsAdu = 2;
    double gainAduPerE = 0.5;
    double mcpGainNonuniformity = 0;  // σ: rms of the MCP's smooth gain map
};

struct SweepConfig {
    int substepsPerFrame = 8;  // 1 = instantaneous samples at each frame's mid time
    // MCP gain setting g → signal multiplier 10^((g − reference) / stepsPerDecade).
    int mcpGainReference = 40;
    double mcpGainStepsPerDecade = 20;
    double speedError = 0;        // e: the tube sweeps at v(1 + e)
    double nonlinearity = 0;      // η: η R/2 rows off the linear sweep at the window's edges
    double jitterRel = 0;         // rms of e from shot to shot
    double focusRowOffsetPx = 0;  // Operate's window centre below nominal, against Focus
};

struct WorldConfig {
    bool ideal = false;
    std::uint64_t seed = 1;
    WorldGeometry geometry;
    SourceConfig source;
    InterferometerConfig interferometer;
    OpticsConfig optics;
    SensorConfig sensor;
    SweepConfig sweep;
};

// The config with `ideal` applied (every effect off, see the table); unchanged otherwise.
WorldConfig effectiveConfig(const WorldConfig& config);

// Checks every field; the error names the key of the table above.
Status validate(const WorldConfig& config);

// Rows of the streak camera's sensor: H + ⌈s (B − 1)⌉ (columns: W).
std::size_t sensorRows(const WorldGeometry& geometry);

// The envelope's config name ("gaussian", "sech2").
const char* envelopeName(PulseEnvelope envelope);

}  // namespace cup::sim

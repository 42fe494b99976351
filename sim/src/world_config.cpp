#include <cup/sim/world_config.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

namespace cup::sim {

namespace {

// Bounds that keep a world renderable on a workstation; beyond them a request is a mistake.
constexpr std::size_t kMaxSide = 8192;
constexpr std::size_t kMaxFrames = 4096;
constexpr double kMaxShear = 64;
constexpr int kMaxSubsteps = 256;
constexpr double kMaxEllipticity = 0.5;
constexpr double kMaxBlurSigmaPx = 10;
constexpr double kMaxOffsetPx = 64;
// A DMD turned or magnified beyond these is a misbuilt setup, not an alignment error.
constexpr double kMaxDmdRotationDeg = 45;
constexpr double kMinDmdMagnification = 0.5;
constexpr double kMaxDmdMagnification = 2;
constexpr double kMaxAdu = 65535;
// Beyond these the effect is no longer a flaw of a working instrument but a broken one.
constexpr double kMaxCurvature = 20;  // rad at the beam radius
constexpr double kMaxGradient = 1;    // × the peak across the sensor
constexpr double kMaxGainNonuniformity = 0.5;

bool finite(double v) { return std::isfinite(v); }

Status requireRange(double value, double low, double high, const char* key, const char* expected) {
    if (!finite(value) || value < low || value > high) {
        return Error::invalidParams(key, expected, value);
    }
    return ok();
}

Status requirePositive(double value, const char* key, const char* expected) {
    if (!finite(value) || value <= 0) return Error::invalidParams(key, expected, value);
    return ok();
}

Status requireOffset(const PixelOffset& offset, double limit, const char* key) {
    if (!finite(offset.x) || !finite(offset.y) || std::abs(offset.x) > limit ||
        std::abs(offset.y) > limit) {
        // Appended piece by piece: GCC 12's -Wrestrict misfires on "[" + string&& at -O2.
        std::string given = "[";
        given += toString(offset.x);
        given += ", ";
        given += toString(offset.y);
        given += "]";
        return Error::invalidParams(
            key, "a finite [x, y] pixel offset within ±" + toString(limit), given);
    }
    return ok();
}

Status validateGeometry(const WorldGeometry& g) {
    if (g.height == 0 || g.height > kMaxSide) {
        return Error::invalidParams("height", "1 to 8192 scene rows",
                                    static_cast<std::int64_t>(g.height));
    }
    if (g.width == 0 || g.width > kMaxSide) {
        return Error::invalidParams("width", "1 to 8192 scene columns",
                                    static_cast<std::int64_t>(g.width));
    }
    if (g.frames == 0 || g.frames > kMaxFrames) {
        return Error::invalidParams("frames", "1 to 4096 frames",
                                    static_cast<std::int64_t>(g.frames));
    }
    CUP_TRY(requirePositive(units::secondsToPs(g.frameInterval), "frame_interval_ps",
                            "a positive, finite frame interval"));
    if (!finite(g.shearPixelsPerFrame) || g.shearPixelsPerFrame <= 0 ||
        g.shearPixelsPerFrame > kMaxShear) {
        return Error::invalidParams("shear_px_per_frame", "a shear above 0 and up to 64 px/frame",
                                    g.shearPixelsPerFrame);
    }
    return ok();
}

Status validateSource(const SourceConfig& s) {
    CUP_TRY(core::validate(core::LightSpringSource{s.l1, s.l2, s.tau, s.tau0}));
    CUP_TRY(requireRange(s.beamRadiusPx, 0, kMaxSide, "beam_radius_px",
                         "a beam radius ≥ 0 px (0: the core's default)"));
    CUP_TRY(requirePositive(s.arm2AmplitudeRatio, "arm2_amplitude_ratio",
                            "a positive field amplitude ratio"));
    CUP_TRY(requirePositive(s.arm2RadiusRatio, "arm2_radius_ratio", "a positive radius ratio"));
    CUP_TRY(requireOffset(s.arm2Offset, kMaxOffsetPx, "arm2_offset_px"));
    CUP_TRY(
        requireOffset(s.beamCentreOffset, static_cast<double>(kMaxSide), "beam_centre_offset_px"));
    CUP_TRY(requireRange(s.ellipticity, 0, kMaxEllipticity, "ellipticity",
                         "an ellipticity between 0 and 0.5"));
    if (!finite(s.ellipticityAxis)) {
        return Error::invalidParams("ellipticity_axis_deg", "a finite angle",
                                    units::radToDeg(s.ellipticityAxis));
    }
    if (!finite(s.petalPhase)) {
        return Error::invalidParams("petal_phase_deg", "a finite angle",
                                    units::radToDeg(s.petalPhase));
    }
    CUP_TRY(requireRange(units::secondsToPs(s.triggerJitter), 0, 1e6, "trigger_jitter_ps",
                         "a jitter half-width ≥ 0 ps"));
    for (double e : s.armEllipticity) {
        CUP_TRY(requireRange(e, 0, kMaxEllipticity, "arm_ellipticity",
                             "[ε1, ε2], each between 0 and 0.5"));
    }
    if (s.perArmEllipticity() && s.ellipticity != 0) {
        return Error::invalidParams("arm_ellipticity",
                                    "either `ellipticity` (both arms) or `arm_ellipticity` (each "
                                    "arm its own), not both: set ellipticity to 0",
                                    s.ellipticity);
    }
    CUP_TRY(requireRange(s.wavefrontCurvature, -kMaxCurvature, kMaxCurvature,
                         "wavefront_curvature_rad", "a curvature phase within ±20 rad"));
    return ok();
}

Status validateOptics(const OpticsConfig& o) {
    CUP_TRY(requireRange(o.sensorBlurSigmaPx, 0, kMaxBlurSigmaPx, "sensor_blur_sigma_px",
                         "a blur σ between 0 and 10 px"));
    CUP_TRY(requireRange(o.maskBlurSigmaPx, 0, kMaxBlurSigmaPx, "mask_blur_sigma_px",
                         "a blur σ between 0 and 10 px"));
    CUP_TRY(requireOffset(o.maskRegistration, kMaxOffsetPx, "mask_registration_px"));
    CUP_TRY(requireRange(units::radToDeg(o.dmdRotation), -kMaxDmdRotationDeg, kMaxDmdRotationDeg,
                         "dmd_rotation_deg", "a DMD rotation within ±45°"));
    CUP_TRY(requireRange(o.dmdMagnification, kMinDmdMagnification, kMaxDmdMagnification,
                        "dmd_magnification", "a DMD magnification between 0.5 and 2"));
    return requireRange(o.backgroundGradient, 0, kMaxGradient, "background_gradient",
                        "a stray-light ramp between 0 and 1 × the peak");
}

Status validateSensor(const SensorConfig& s) {
    CUP_TRY(requireRange(s.peakPhotoelectrons, 0, 1e12, "peak_photoelectrons",
                         "a photoelectron count ≥ 0"));
    CUP_TRY(requireRange(s.uniformPhotoelectrons, 0, 1e12, "uniform_photoelectrons",
                         "a photoelectron count ≥ 0"));
    CUP_TRY(requireRange(s.pointPhotoelectrons, 0, 1e15, "point_photoelectrons",
                         "a photoelectron count ≥ 0"));
    CUP_TRY(requireRange(s.excessNoiseFactor, 1, 100, "excess_noise_factor",
                         "an excess noise factor between 1 (none) and 100"));
    CUP_TRY(requireRange(s.readNoiseE, 0, 1e6, "read_noise_e", "a read noise ≥ 0 e⁻"));
    CUP_TRY(requireRange(s.darkOffsetAdu, 0, kMaxAdu, "dark_offset_adu",
                         "a dark offset between 0 and 65535 ADU"));
    CUP_TRY(requireRange(s.fixedPatternRmsAdu, 0, kMaxAdu, "fixed_pattern_rms_adu",
                         "a fixed-pattern rms ≥ 0 ADU"));
    CUP_TRY(requireRange(s.gainAduPerE, 1e-6, 1e6, "gain_adu_per_e", "a positive gain"));
    CUP_TRY(requireRange(s.mcpGainNonuniformity, 0, kMaxGainNonuniformity,
                         "mcp_gain_nonuniformity", "a gain map rms between 0 and 0.5"));
    return ok();
}

Status validateSweep(const SweepConfig& s) {
    if (s.substepsPerFrame < 1 || s.substepsPerFrame > kMaxSubsteps) {
        return Error::invalidParams("sweep_substeps", "1 to 256 sub-steps per frame",
                                    static_cast<std::int64_t>(s.substepsPerFrame));
    }
    if (s.mcpGainReference < 0 || s.mcpGainReference > 63) {
        return Error::invalidParams("mcp_gain_reference", "an MCP gain setting between 0 and 63",
                                    static_cast<std::int64_t>(s.mcpGainReference));
    }
    CUP_TRY(requireRange(s.mcpGainStepsPerDecade, 1, 1e6, "mcp_gain_steps_per_decade",
                         "at least 1 gain step per decade"));
    // Beyond these the sweep is no longer a streak camera's (a fifth off, or folding back).
    CUP_TRY(requireRange(s.speedError, -0.2, 0.2, "sweep_speed_error",
                         "a relative sweep speed error within ±0.2"));
    CUP_TRY(requireRange(s.nonlinearity, -0.2, 0.2, "sweep_nonlinearity",
                         "a nonlinearity within ±0.2 (the sweep stays monotonic)"));
    CUP_TRY(requireRange(s.jitterRel, 0, 0.05, "sweep_jitter_rel",
                         "a shot-to-shot rms of the speed error between 0 and 0.05"));
    CUP_TRY(requireRange(s.focusRowOffsetPx, -64, 64, "focus_row_offset_px",
                         "a Focus-to-Operate row offset within ±64 rows"));
    return ok();
}

}  // namespace

WorldConfig effectiveConfig(const WorldConfig& config) {
    if (!config.ideal) return config;
    WorldConfig c = config;
    c.source.arm2AmplitudeRatio = 1;
    c.source.arm2RadiusRatio = 1;
    c.source.arm2Offset = {};
    c.source.beamCentreOffset = {};
    c.source.ellipticity = 0;
    c.source.randomEllipticityAxis = false;
    c.source.petalPhase = 0;
    c.source.randomPetalPhase = false;
    c.source.triggerJitter = 0;
    c.source.armEllipticity = {0, 0};
    c.source.wavefrontCurvature = 0;
    c.optics = {0, 0, {}, 0, 1, 0};
    c.sensor.mcpGainNonuniformity = 0;
    c.sensor.photonNoise = false;
    c.sensor.excessNoiseFactor = 1;
    c.sensor.readNoiseE = 0;
    c.sensor.darkOffsetAdu = 0;
    c.sensor.fixedPatternRmsAdu = 0;
    c.sensor.gainAduPerE = 1;
    c.sweep.substepsPerFrame = 1;
    c.sweep.speedError = 0;
    c.sweep.nonlinearity = 0;
    c.sweep.jitterRel = 0;
    c.sweep.focusRowOffsetPx = 0;
    return c;
}

Status validate(const WorldConfig& config) {
    CUP_TRY(validateGeometry(config.geometry));
    CUP_TRY(validateSource(config.source));
    CUP_TRY(requireRange(units::secondsToFs(config.interferometer.delayZeroOffset), -1e6, 1e6,
                         "delay_zero_offset_fs", "a finite offset within ±1e6 fs"));
    CUP_TRY(validateOptics(config.optics));
    CUP_TRY(validateSensor(config.sensor));
    return validateSweep(config.sweep);
}

const char* envelopeName(PulseEnvelope envelope) {
    return envelope == PulseEnvelope::kSech2 ? "sech2" : "gaussian";
}

std::size_t sensorRows(const WorldGeometry& g) {
    // The tolerance keeps a shear like 0.1 × 10 from rounding up to an extra row.
    const double span = g.shearPixelsPerFrame * static_cast<double>(g.frames - 1);
    return g.height + static_cast<std::size_t>(std::ceil(span - 1e-9));
}

}  // namespace cup::sim

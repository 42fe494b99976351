// The world's knobs as config JSON (the keys of world_config.h's table), both ways.

#include <array>
#include <limits>

#include <cup/core/units.h>
#include <cup/drivers/device_config_fields.h>
#include <cup/sim/lab.h>

namespace cup::sim {

namespace {

using Json = nlohmann::json;
using drivers::ConfigFields;

// Type checks only; the physical ranges are validate(WorldConfig)'s, so that one place says
// what a world accepts.
constexpr double kAny = std::numeric_limits<double>::max();
constexpr std::int64_t kAnyCount = 1'000'000'000;

Status readOffset(const ConfigFields& f, const char* key, PixelOffset& offset) {
    std::array<double, 2> xy{offset.x, offset.y};
    CUP_TRY(f.readArray(key, xy, -kAny, kAny));
    offset = {xy[0], xy[1]};
    return ok();
}

Status readScaled(const ConfigFields& f, const char* key, double& seconds, double perUnit) {
    double value = seconds / perUnit;
    CUP_TRY(f.read(key, value, -kAny, kAny));
    seconds = value * perUnit;
    return ok();
}

Status readGeometry(const ConfigFields& f, WorldGeometry& g) {
    CUP_TRY(f.read("height", g.height, 0, kAnyCount));
    CUP_TRY(f.read("width", g.width, 0, kAnyCount));
    CUP_TRY(f.read("frames", g.frames, 0, kAnyCount));
    CUP_TRY(readScaled(f, "frame_interval_ps", g.frameInterval, units::kPicosecond));
    return f.read("shear_px_per_frame", g.shearPixelsPerFrame, -kAny, kAny);
}

Status readSource(const ConfigFields& f, SourceConfig& s) {
    CUP_TRY(f.read("l1", s.l1, -1000, 1000));
    CUP_TRY(f.read("l2", s.l2, -1000, 1000));
    CUP_TRY(readScaled(f, "tau_ps", s.tau, units::kPicosecond));
    CUP_TRY(readScaled(f, "tau0_fs", s.tau0, units::kFemtosecond));
    CUP_TRY(f.read("beam_radius_px", s.beamRadiusPx, -kAny, kAny));
    CUP_TRY(f.read("arm2_amplitude_ratio", s.arm2AmplitudeRatio, -kAny, kAny));
    CUP_TRY(f.read("arm2_radius_ratio", s.arm2RadiusRatio, -kAny, kAny));
    CUP_TRY(readOffset(f, "arm2_offset_px", s.arm2Offset));
    CUP_TRY(readOffset(f, "beam_centre_offset_px", s.beamCentreOffset));
    CUP_TRY(f.read("ellipticity", s.ellipticity, -kAny, kAny));
    CUP_TRY(readScaled(f, "ellipticity_axis_deg", s.ellipticityAxis, units::degToRad(1.0)));
    CUP_TRY(f.read("random_ellipticity_axis", s.randomEllipticityAxis));
    CUP_TRY(readScaled(f, "petal_phase_deg", s.petalPhase, units::degToRad(1.0)));
    CUP_TRY(f.read("random_petal_phase", s.randomPetalPhase));
    CUP_TRY(readScaled(f, "trigger_jitter_ps", s.triggerJitter, units::kPicosecond));
    CUP_TRY(f.readArray("arm_ellipticity", s.armEllipticity, -kAny, kAny));
    CUP_TRY(f.read("wavefront_curvature_rad", s.wavefrontCurvature, -kAny, kAny));
    std::string envelope = envelopeName(s.envelope);
    CUP_TRY(f.readChoice("envelope", envelope, {"gaussian", "sech2"}));
    s.envelope = envelope == "sech2" ? PulseEnvelope::kSech2 : PulseEnvelope::kGaussian;
    return ok();
}

Status readSensorAndSweep(const ConfigFields& f, WorldConfig& c) {
    SensorConfig& s = c.sensor;
    CUP_TRY(f.read("peak_photoelectrons", s.peakPhotoelectrons, -kAny, kAny));
    CUP_TRY(f.read("uniform_photoelectrons", s.uniformPhotoelectrons, -kAny, kAny));
    CUP_TRY(f.read("point_photoelectrons", s.pointPhotoelectrons, -kAny, kAny));
    CUP_TRY(f.read("photon_noise", s.photonNoise));
    CUP_TRY(f.read("excess_noise_factor", s.excessNoiseFactor, -kAny, kAny));
    CUP_TRY(f.read("read_noise_e", s.readNoiseE, -kAny, kAny));
    CUP_TRY(f.read("dark_offset_adu", s.darkOffsetAdu, -kAny, kAny));
    CUP_TRY(f.read("fixed_pattern_rms_adu", s.fixedPatternRmsAdu, -kAny, kAny));
    CUP_TRY(f.read("gain_adu_per_e", s.gainAduPerE, -kAny, kAny));
    CUP_TRY(f.read("sweep_substeps", c.sweep.substepsPerFrame, -kAnyCount, kAnyCount));
    CUP_TRY(f.read("mcp_gain_reference", c.sweep.mcpGainReference, -kAnyCount, kAnyCount));
    CUP_TRY(f.read("mcp_gain_steps_per_decade", c.sweep.mcpGainStepsPerDecade, -kAny, kAny));
    CUP_TRY(f.read("sweep_speed_error", c.sweep.speedError, -kAny, kAny));
    CUP_TRY(f.read("sweep_nonlinearity", c.sweep.nonlinearity, -kAny, kAny));
    CUP_TRY(f.read("sweep_jitter_rel", c.sweep.jitterRel, -kAny, kAny));
    return f.read("focus_row_offset_px", c.sweep.focusRowOffsetPx, -kAny, kAny);
}

Json offsetJson(const PixelOffset& o) { return Json::array({o.x, o.y}); }

}  // namespace

Expected<WorldConfig> parseWorldConfig(const Json& world, const std::string& where) {
    auto opened = ConfigFields::open(world, where,
                                     {"ideal",
                                      "seed",
                                      "height",
                                      "width",
                                      "frames",
                                      "frame_interval_ps",
                                      "shear_px_per_frame",
                                      "l1",
                                      "l2",
                                      "tau_ps",
                                      "tau0_fs",
                                      "beam_radius_px",
                                      "arm2_amplitude_ratio",
                                      "arm2_radius_ratio",
                                      "arm2_offset_px",
                                      "beam_centre_offset_px",
                                      "ellipticity",
                                      "ellipticity_axis_deg",
                                      "random_ellipticity_axis",
                                      "petal_phase_deg",
                                      "random_petal_phase",
                                      "trigger_jitter_ps",
                                      "delay_zero_offset_fs",
                                      "sensor_blur_sigma_px",
                                      "mask_blur_sigma_px",
                                      "mask_registration_px",
                                      "dmd_rotation_deg",
                                      "dmd_magnification",
                                      "peak_photoelectrons",
                                      "uniform_photoelectrons",
                                      "point_photoelectrons",
                                      "photon_noise",
                                      "excess_noise_factor",
                                      "read_noise_e",
                                      "dark_offset_adu",
                                      "fixed_pattern_rms_adu",
                                      "gain_adu_per_e",
                                      "sweep_substeps",
                                      "mcp_gain_reference",
                                      "mcp_gain_steps_per_decade",
                                      "sweep_speed_error",
                                      "sweep_nonlinearity",
                                      "sweep_jitter_rel",
                                      "focus_row_offset_px",
                                      "arm_ellipticity",
                                      "wavefront_curvature_rad",
                                      "envelope",
                                      "background_gradient",
                                      "mcp_gain_nonuniformity"});
    if (!opened) return fail(std::move(opened).error());
    const ConfigFields& f = *opened;
    WorldConfig c;
    CUP_TRY(f.read("ideal", c.ideal));
    CUP_TRY(f.read("seed", c.seed));
    CUP_TRY(readGeometry(f, c.geometry));
    CUP_TRY(readSource(f, c.source));
    CUP_TRY(readScaled(f, "delay_zero_offset_fs", c.interferometer.delayZeroOffset,
                       units::kFemtosecond));
    CUP_TRY(f.read("sensor_blur_sigma_px", c.optics.sensorBlurSigmaPx, -kAny, kAny));
    CUP_TRY(f.read("mask_blur_sigma_px", c.optics.maskBlurSigmaPx, -kAny, kAny));
    CUP_TRY(readOffset(f, "mask_registration_px", c.optics.maskRegistration));
    CUP_TRY(readScaled(f, "dmd_rotation_deg", c.optics.dmdRotation, units::degToRad(1.0)));
    CUP_TRY(f.read("dmd_magnification", c.optics.dmdMagnification, -kAny, kAny));
    CUP_TRY(f.read("background_gradient", c.optics.backgroundGradient, -kAny, kAny));
    CUP_TRY(f.read("mcp_gain_nonuniformity", c.sensor.mcpGainNonuniformity, -kAny, kAny));
    CUP_TRY(readSensorAndSweep(f, c));
    if (auto valid = validate(effectiveConfig(c)); !valid) {
        return fail(drivers::prefixField(std::move(valid).error(), where));
    }
    return c;
}

Json worldConfigToJson(const WorldConfig& c) {
    const SourceConfig& s = c.source;
    return Json{
        {"ideal", c.ideal},
        {"seed", c.seed},
        {"height", c.geometry.height},
        {"width", c.geometry.width},
        {"frames", c.geometry.frames},
        {"frame_interval_ps", units::secondsToPs(c.geometry.frameInterval)},
        {"shear_px_per_frame", c.geometry.shearPixelsPerFrame},
        {"l1", s.l1},
        {"l2", s.l2},
        {"tau_ps", units::secondsToPs(s.tau)},
        {"tau0_fs", units::secondsToFs(s.tau0)},
        {"beam_radius_px", s.beamRadiusPx},
        {"arm2_amplitude_ratio", s.arm2AmplitudeRatio},
        {"arm2_radius_ratio", s.arm2RadiusRatio},
        {"arm2_offset_px", offsetJson(s.arm2Offset)},
        {"beam_centre_offset_px", offsetJson(s.beamCentreOffset)},
        {"ellipticity", s.ellipticity},
        {"ellipticity_axis_deg", units::radToDeg(s.ellipticityAxis)},
        {"random_ellipticity_axis", s.randomEllipticityAxis},
        {"petal_phase_deg", units::radToDeg(s.petalPhase)},
        {"random_petal_phase", s.randomPetalPhase},
        {"trigger_jitter_ps", units::secondsToPs(s.triggerJitter)},
        {"delay_zero_offset_fs", units::secondsToFs(c.interferometer.delayZeroOffset)},
        {"sensor_blur_sigma_px", c.optics.sensorBlurSigmaPx},
        {"mask_blur_sigma_px", c.optics.maskBlurSigmaPx},
        {"mask_registration_px", offsetJson(c.optics.maskRegistration)},
        {"dmd_rotation_deg", units::radToDeg(c.optics.dmdRotation)},
        {"dmd_magnification", c.optics.dmdMagnification},
        {"peak_photoelectrons", c.sensor.peakPhotoelectrons},
        {"uniform_photoelectrons", c.sensor.uniformPhotoelectrons},
        {"point_photoelectrons", c.sensor.pointPhotoelectrons},
        {"photon_noise", c.sensor.photonNoise},
        {"excess_noise_factor", c.sensor.excessNoiseFactor},
        {"read_noise_e", c.sensor.readNoiseE},
        {"dark_offset_adu", c.sensor.darkOffsetAdu},
        {"fixed_pattern_rms_adu", c.sensor.fixedPatternRmsAdu},
        {"gain_adu_per_e", c.sensor.gainAduPerE},
        {"sweep_substeps", c.sweep.substepsPerFrame},
        {"mcp_gain_reference", c.sweep.mcpGainReference},
        {"mcp_gain_steps_per_decade", c.sweep.mcpGainStepsPerDecade},
        {"sweep_speed_error", c.sweep.speedError},
        {"sweep_nonlinearity", c.sweep.nonlinearity},
        {"sweep_jitter_rel", c.sweep.jitterRel},
        {"focus_row_offset_px", c.sweep.focusRowOffsetPx},
        {"arm_ellipticity", Json::array({s.armEllipticity[0], s.armEllipticity[1]})},
        {"wavefront_curvature_rad", s.wavefrontCurvature},
        {"envelope", envelopeName(s.envelope)},
        {"background_gradient", c.optics.backgroundGradient},
        {"mcp_gain_nonuniformity", c.sensor.mcpGainNonuniformity},
    };
}

}  // namespace cup::sim

// sim.get: what is physically true in the simulated lab now, and in its last shot.

#include <cup/core/units.h>

#include "lab_impl.h"

namespace cup::sim {

namespace {

using Json = nlohmann::json;
using units::radPerSecondToDegPerPs;
using units::secondsToFs;
using units::secondsToPs;

const char* illuminationName(IlluminationKind kind) {
    switch (kind) {
        case IlluminationKind::kLightSpring:
            return "light_spring";
        case IlluminationKind::kUniform:
            return "uniform";
        case IlluminationKind::kPoint:
            return "point";
        case IlluminationKind::kDark:
            return "dark";
        case IlluminationKind::kFlat:
            return "flat";
        case IlluminationKind::kPulseTrain:
            return "pulse_train";
    }
    return "unknown";
}

Json streakJson(const StreakSettings& s, double frameInterval, double mcpMultiplier) {
    return Json{{"time_range_ps", secondsToPs(s.timeRange)},
                {"mcp_gain", s.mcpGain},
                {"mode", s.mode == StreakMode::kFocus ? "Focus" : "Operate"},
                {"shutter", s.shutterOpen ? "Open" : "Closed"},
                {"frame_interval_ps", secondsToPs(frameInterval)},
                {"mcp_multiplier", mcpMultiplier}};
}

Json shotJson(const ShotTruth& t) {
    return Json{
        {"shot_index", t.shotIndex},
        {"illumination", illuminationName(t.illumination)},
        {"mode", t.mode == StreakMode::kFocus ? "Focus" : "Operate"},
        {"shutter", t.shutterOpen ? "Open" : "Closed"},
        {"frame_interval_ps", secondsToPs(t.frameInterval)},
        {"mcp_multiplier", t.mcpMultiplier},
        {"commanded_delay_fs", secondsToFs(t.commandedDelay)},
        {"true_delay_fs", secondsToFs(t.trueDelay)},
        {"chirp_rad_per_ps2", units::radPerS2ToRadPerPs2(t.chirp)},
        {"beat_rad_per_ps", t.beat * units::kPicosecond},
        {"omega_deg_per_ps", radPerSecondToDegPerPs(t.omega)},
        {"petal_phase_deg", units::radToDeg(t.petalPhase)},
        {"pulse_centre_ps", secondsToPs(t.pulseCentre)},
        {"sweep_speed_error", t.sweepSpeedError},
        {"ellipticity", t.ellipticity},
        {"ellipticity_axis_deg", units::radToDeg(t.ellipticityAxis)},
        {"arm2_ellipticity", t.arm2Ellipticity},
        {"arm2_ellipticity_axis_deg", units::radToDeg(t.arm2EllipticityAxis)},
        {"wavefront_curvature_rad", t.wavefrontCurvature},
        {"gradient_direction_deg", units::radToDeg(t.gradientDirection)},
        {"arm1_centre_px", Json::array({t.arm1CentreColumn, t.arm1CentreRow})},
        {"arm2_centre_px", Json::array({t.arm2CentreColumn, t.arm2CentreRow})},
        {"arm1_radius_px", t.arm1RadiusPx},
        {"arm2_radius_px", t.arm2RadiusPx},
        {"arm2_amplitude_ratio", t.arm2AmplitudeRatio},
        {"photon_scale", t.photonScale},
        {"peak_photoelectrons", t.peakPhotoelectrons},
    };
}

}  // namespace

Json SimLab::truth() const {
    Json out;
    {
        std::lock_guard lock(impl_->worldMutex);
        Impl& lab = *impl_;
        lab.syncWorldLocked();
        const World& w = lab.world;
        const WorldConfig& c = w.config();
        const SourceConfig& s = c.source;
        const Illumination& light = w.illumination();
        out = Json{
            {"source",
             {{"l1", s.l1},
              {"l2", s.l2},
              {"tau_ps", secondsToPs(s.tau)},
              {"tau0_fs", secondsToFs(s.tau0)},
              {"beam_radius_px", s.beamRadiusPx},
              {"ellipticity", s.ellipticity},
              {"trigger_jitter_ps", secondsToPs(s.triggerJitter)}}},
            {"delay_zero_offset_fs", secondsToFs(c.interferometer.delayZeroOffset)},
            {"peak_photoelectrons", c.sensor.peakPhotoelectrons},
            {"noise",
             {{"photon_noise", c.sensor.photonNoise},
              {"excess_noise_factor", c.sensor.excessNoiseFactor},
              {"read_noise_e", c.sensor.readNoiseE},
              {"dark_offset_adu", c.sensor.darkOffsetAdu},
              {"fixed_pattern_rms_adu", c.sensor.fixedPatternRmsAdu},
              {"gain_adu_per_e", c.sensor.gainAduPerE}}},
            {"seed", c.seed},
            {"ideal", c.ideal},
            {"stage_position_um", lab.stage->positionUm()},
            {"stage_zero_position_um", lab.config.stageZeroPositionUm},
            {"commanded_delay_fs", secondsToFs(w.commandedDelay())},
            {"true_delay_fs", secondsToFs(w.trueDelay())},
            {"streak", streakJson(w.streak(), w.frameInterval(), w.mcpMultiplier())},
            {"illumination",
             {{"kind", illuminationName(light.kind)},
              {"point_px", Json::array({light.pointColumn, light.pointRow})},
              {"flat_photoelectrons", light.flatPhotoelectrons},
              {"pulse_spacing_ps", secondsToPs(light.pulseSpacing)},
              {"spot_photoelectrons", light.spotPhotoelectrons}}},
            {"sweep",
             {{"sweep_speed_error", c.sweep.speedError},
              {"sweep_nonlinearity", c.sweep.nonlinearity},
              {"sweep_jitter_rel", c.sweep.jitterRel},
              {"focus_row_offset_px", c.sweep.focusRowOffsetPx}}},
            {"dmd",
             {{"displaying", lab.dmd->displayedPattern().has_value()},
              {"mask_origin", Json::array({lab.origin.row, lab.origin.column})},
              {"mask_sha256", lab.shownWindow ? drivers::sha256Hex(*lab.shownWindow) : ""}}},
            {"sensor", Json::array({w.sensorHeight(), w.sensorWidth()})},
            {"next_shot_index", w.nextShotIndex()},
            {"last_shot", w.lastShot() ? shotJson(w.lastShot()->truth) : Json(nullptr)},
            {"world", worldConfigToJson(c)},
        };
    }
    out["faults"] = activeFaults();
    return out;
}

}  // namespace cup::sim

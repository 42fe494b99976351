#pragma once
// The simulated lab's single physical truth: source, interferometer, the mask the DMD shows
// as the optics image it, the streak sweep and the sensor. The simulated camera, DMD and stage
// drive it; tests read its truth. Its forward model is written independently of core's
// CupOperator (a test holds the two against each other on an ideal world).
//
// What a shot is (the conventions core shares, PHYSICS.md):
// - Scene: eq. 3 with per-arm amplitude, radius and centre, an elliptical beam and Gaussian
//   envelopes (intensity FWHM τ) centred at the jittered pulse peak t_p ∓ δt/2 (arm 1 first).
//   Rows grow downward, y = −(row − centre). The beat phase is δω (t − t_p) + φ: φ is the
//   petal phase at the pulse peak. Frame k's mid time is (k − (B−1)/2) Δt_f.
// - Sweep: at time t the masked scene lands at a row offset o(t) = s (t − t₀) / Δt_f, t₀ being
//   frame 0's mid time, so frame k spans o ∈ [s k − s/2, s k + s/2]. Each frame is integrated
//   over `sweep_substeps` equal sub-steps (mid-points), each shifted by its fractional offset
//   with linear interpolation along the rows. The sensor is exactly (H + ⌈s(B−1)⌉) × W: what
//   the first half of frame 0 pushes above row 0 (offsets < 0) and the last half of frame B−1
//   pushes past the last row is lost, as is anything else beyond the edges (for s = 1 and many
//   sub-steps, 1/8 of one image row's share at each end). One sub-step: each frame sampled at
//   its mid time at offset s k, which is core's operator.
// - Mask: each DMD mirror is a unit square, carried onto the scene grid by the DMD's rotation
//   and magnification about the mask's centre and the registration shift, and blurred by the
//   optics; a scene pixel sees that transmission averaged over its own area (with no blur, turn
//   or shift: the nominal mask exactly). Mirrors outside the H × W pattern are off.
// - Sensor blur: a sampled, normalised Gaussian on the sensor after the sweep; light blurred
//   off the sensor is lost.
// - Then, on the photocathode image: stray light (background_gradient, light-spring shots
//   only) and the MCP's gain map (every shot), before the noise (world_config.h).
// - Randomness: a shot's random draws (jitter, phase, axis, noise) come from counter-based
//   streams of (seed, shot index), so shot k is the same whatever was rendered before it and
//   however many threads render it. The fixed pattern comes from the seed alone.
//
// Not thread-safe for concurrent mutation; const calls (render included) may run concurrently
// with each other. No I/O, no threads of its own (OpenMP inside the kernels).

#include <cstdint>
#include <optional>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/raw_frame.h>
#include <cup/sim/illumination.h>
#include <cup/sim/streak_settings.h>
#include <cup/sim/world_config.h>

namespace cup::sim {

// What was physically true during one shot (SI, radians; pixel positions on the scene grid).
struct ShotTruth {
    std::uint64_t shotIndex = 0;
    IlluminationKind illumination = IlluminationKind::kLightSpring;
    StreakMode mode = StreakMode::kOperate;
    bool shutterOpen = true;
    double frameInterval = 0;  // s
    double mcpMultiplier = 1;
    double commandedDelay = 0;  // s
    double trueDelay = 0;       // s, commanded − delay_zero_offset
    double chirp = 0;           // C, rad/s²
    double beat = 0;            // δω = C δt_true, rad/s
    double omega = 0;           // Ω = δω / (l1 − l2), rad/s, > 0 counter-clockwise (y up)
    double petalPhase = 0;      // φ at the pulse peak, rad
    double pulseCentre = 0;     // t_p against the window centre (trigger jitter), s
    double sweepSpeedError = 0;  // e of this shot: sweep_speed_error plus its jitter
    double ellipticity = 0;
    double ellipticityAxis = 0;  // rad, counter-clockwise from +x (y up)
    double arm2Ellipticity = 0;  // arm 1's are the two above
    double arm2EllipticityAxis = 0;
    double wavefrontCurvature = 0;  // κ, rad
    // The stray-light ramp's direction of rise, rad, counter-clockwise from +x (y up); drawn on
    // every shot, used where background_gradient > 0.
    double gradientDirection = 0;
    double arm1CentreColumn = 0, arm1CentreRow = 0;
    double arm2CentreColumn = 0, arm2CentreRow = 0;
    double arm1RadiusPx = 0, arm2RadiusPx = 0;
    double arm2AmplitudeRatio = 1;
    // Expected photocathode e⁻ per unit of the noise-free rendering before photometry: for a
    // light spring, of |E|² (eq. 3, normalised LG modes) times the imaged mask, summed over
    // the frames as core's operator sums them (each frame the mean over its sub-steps); for
    // the lamps, the configured count (uniform_photoelectrons, point_photoelectrons).
    double photonScale = 0;
    double peakPhotoelectrons = 0;  // the brightest pixel of the expected photocathode image
};

struct Shot {
    core::RawFrame frame;           // what the readout camera delivers
    core::Image expectedElectrons;  // noise-free mean, e⁻ at the sensor (photocathode × MCP)
    ShotTruth truth;
};

class World {
public:
    static Expected<World> create(const WorldConfig& config);

    const WorldConfig& config() const { return config_; }  // with `ideal` applied
    std::size_t sensorHeight() const;
    std::size_t sensorWidth() const;

    // The DMD's pattern, H × W, each value 0 or 1. A new world shows every mirror on.
    Status setMask(const core::Image& binaryMask);
    const core::Image& nominalMask() const { return nominalMask_; }
    // The mask as the optics image it on the scene grid (blur, registration error).
    const core::Image& imagedMask() const { return imagedMask_; }

    Status setStreak(const StreakSettings& settings);
    const StreakSettings& streak() const { return streak_; }
    double frameInterval() const;
    double mcpMultiplier() const;

    // The delay the stage commands (s); the light sees it minus delay_zero_offset.
    Status setCommandedDelay(double delay);
    double commandedDelay() const { return commandedDelay_; }
    double trueDelay() const;

    Status setIllumination(const Illumination& illumination);
    const Illumination& illumination() const { return illumination_; }

    // Shot `shotIndex` with the current settings; touches nothing.
    Expected<Shot> render(std::uint64_t shotIndex) const;
    // The next shot (index nextShotIndex(), then advanced), kept as lastShot().
    Expected<core::RawFrame> acquire();
    std::uint64_t nextShotIndex() const { return nextShotIndex_; }
    void setNextShotIndex(std::uint64_t index) { nextShotIndex_ = index; }
    const std::optional<Shot>& lastShot() const { return lastShot_; }

    // The scene itself for shot `shotIndex` (before the mask): each of the B frames the mean
    // of I(x, y, t) over its sub-steps, in arbitrary units (scale before comparing). What a
    // perfect reconstruction would recover; for PSNR figures and tests.
    Expected<core::Cube> sceneFrames(std::uint64_t shotIndex) const;

    // The dark offset's fixed pattern (ADU, sensor shape), identical in every frame.
    const core::Image& fixedPattern() const { return fixedPattern_; }
    // The MCP's gain map 1 + σ·n (sensor shape); empty when mcp_gain_nonuniformity is 0.
    const core::Image& gainMap() const { return gainMap_; }

private:
    explicit World(const WorldConfig& config);

    WorldConfig config_;
    core::Image nominalMask_;
    core::Image imagedMask_;
    core::Image fixedPattern_;
    core::Image gainMap_;  // empty when the MCP is uniform
    StreakSettings streak_;
    Illumination illumination_;
    double commandedDelay_ = 0;
    std::uint64_t nextShotIndex_ = 0;
    std::optional<Shot> lastShot_;
};

}  // namespace cup::sim

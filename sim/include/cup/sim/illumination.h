#pragma once
// What lights the scene plane in front of the DMD. Everything passes through the mask the DMD
// shows (load an all-on pattern to measure the PSF). Value type; thread-safe.

#include <cstddef>

namespace cup::sim {

enum class IlluminationKind {
    kLightSpring,  // the interferometer's output: the measurement
    kUniform,      // a flat lamp, constant in time: mask calibration (Focus mode)
    kPoint,        // a point-like lamp, constant in time: the sensor PSF (Focus mode)
    kDark,         // nothing: dark offset, fixed pattern and read noise only
    kFlat,         // the flat lamp dialled to a level: photon transfer (Operate mode)
    // An etalon's pulse train: a point spot of short pulses (each ≪ a frame: one instant),
    // `pulseSpacing` apart, arriving at t_p + k·spacing for every integer k, t_p the shot's
    // trigger jitter; those inside the sweep window are recorded. Time-axis calibration.
    kPulseTrain,
};

struct Illumination {
    IlluminationKind kind = IlluminationKind::kLightSpring;
    // The point source on the scene grid, in pixels (fractional positions are shared
    // bilinearly between the four nearest pixels); < 0 → (W/2, H/2), a pixel centre.
    double pointColumn = -1;
    double pointRow = -1;
    // The flat lamp's level: expected photoelectrons per scene pixel at the photocathode, over
    // the exposure (Focus) or the sweep window (Operate), as uniform_photoelectrons is.
    double flatPhotoelectrons = 0;
    // The pulse train: the etalon's round-trip time (s).
    double pulseSpacing = 0;
    // The point lamp's count over the exposure (Focus) or the sweep window (Operate), or each
    // etalon pulse's (in Focus the spot with one pulse's count); 0 → point_photoelectrons.
    double spotPhotoelectrons = 0;

    static Illumination lightSpring() { return {}; }
    static Illumination uniform() { return {IlluminationKind::kUniform}; }
    static Illumination dark() { return {IlluminationKind::kDark}; }
    static Illumination point(double column = -1, double row = -1, double photoelectrons = 0) {
        return {IlluminationKind::kPoint, column, row, 0, 0, photoelectrons};
    }
    static Illumination flat(double photoelectrons) {
        return {IlluminationKind::kFlat, -1, -1, photoelectrons};
    }
    static Illumination pulseTrain(double spacing, double photoelectronsPerPulse = 0,
                                   double column = -1, double row = -1) {
        return {IlluminationKind::kPulseTrain, column, row, 0, spacing, photoelectronsPerPulse};
    }
};

}  // namespace cup::sim

// calibrate.sweep on the simulated lab: the etalon's pulse train and the constant spot recover
// the sweep the world was given (which the daemon is not told), calibration.get shows it and
// says when the time range makes it stale, and a shot's Ω needs it: within 1 % of theory with
// it, visibly off (or untrusted) without.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// A tube unlike the nominal sweep (0.5 rows/ps, linear, no Focus offset).
constexpr double kSpeedError = 0.03;
constexpr double kNonlinearity = 0.02;
constexpr double kFocusOffsetPx = 2;
// The default world's nominal sweep: s = 1 row per frame of 2 ps, B = 32.
constexpr double kNominalRowsPerPs = 0.5;
constexpr double kWindowPs = 64;
constexpr double kFrames = 32;

Json distortedWorld(bool etalon) {
    Json j{{"sim",
            {{"world",
              {{"sweep_speed_error", kSpeedError},
               {"sweep_nonlinearity", kNonlinearity},
               {"focus_row_offset_px", kFocusOffsetPx}}}}}};
    if (!etalon) j["etalon"] = nullptr;  // merge_patch: no etalon configured
    return j;
}

// PHYSICS.md's r(t), rows below the Focus image, t in ps from the window centre.
double trueRow(double tPs) {
    const double v = kNominalRowsPerPs * (1 + kSpeedError);
    const double span = v * kWindowPs;
    const double edge = 2 * tPs / kWindowPs;
    return (kFrames - 1) / 2 + kFocusOffsetPx + v * tPs + kNonlinearity * span / 2 * edge * edge;
}

double measuredRow(const Json& sweep, double tPs) {
    return sweep["centre_row_px"].get<double>() + sweep["rows_per_ps"].get<double>() * tPs +
           sweep["curvature_rows_per_ps2"].get<double>() * tPs * tPs;
}

void expectWorldSweep(const Json& sweep) {
    ASSERT_TRUE(sweep.is_object()) << sweep.dump();
    const double speed = kNominalRowsPerPs * (1 + kSpeedError);
    EXPECT_NEAR(sweep["rows_per_ps"].get<double>(), speed, 0.002 * speed) << sweep.dump();
    EXPECT_NEAR(sweep["nonlinearity"].get<double>(), kNonlinearity, 0.002) << sweep.dump();
    // The time axis over the whole window, against the world's: a tenth of a frame (s = 1).
    double worst = 0;
    for (double t = -kWindowPs / 2; t <= kWindowPs / 2; t += 0.5) {
        worst = std::max(worst, std::abs(measuredRow(sweep, t) - trueRow(t)));
    }
    std::printf("[ sweep ] speed %.5f rows/ps (true %.5f, %+.3f %%, stderr %.3f %%), η %.4f ± %.4f "
                "(true %.4f), centre row %.3f (true %.3f), worst row error %.3f\n",
                sweep["rows_per_ps"].get<double>(), speed,
                100 * (sweep["rows_per_ps"].get<double>() / speed - 1),
                100 * sweep["speed_relative_stderr"].get<double>(),
                sweep["nonlinearity"].get<double>(), sweep["nonlinearity_stderr"].get<double>(),
                kNonlinearity, sweep["centre_row_px"].get<double>(), trueRow(0), worst);
    EXPECT_LT(worst, 0.1) << sweep.dump();
    EXPECT_GT(sweep["rows_per_ps_stderr"].get<double>(), 0.0);
    EXPECT_LT(sweep["speed_relative_stderr"].get<double>(), 0.001);
}

bool hasWarning(const Json& shot, const std::string& part) {
    for (const auto& w : shot["analysis"]["warnings"]) {
        if (w.get<std::string>().find(part) != std::string::npos) return true;
    }
    return false;
}

double theoryOmega(double delayFs) {
    auto t = core::rotationTheory({1, -1, units::psToSeconds(40), units::fsToSeconds(48)},
                                  units::fsToSeconds(delayFs), 2e-12);
    return t ? units::radPerSecondToDegPerPs(t->omega) : std::nan("");
}

class CalibrationSweep : public LabDaemonTest {
protected:
    CalibrationSweep() : LabDaemonTest(distortedWorld(true), false) {}
};

TEST_F(CalibrationSweep, PulseTrainFindsTheWorldsSweepAndGoesStaleWithTheTimeRange) {
    auto noDark = client_.call("calibrate.sweep", Json::object(), milliseconds(60000));
    ASSERT_FALSE(noDark);
    EXPECT_EQ(noDark.error().code, ErrorCode::kInvalidState) << noDark.error().message;
    auto badSpacing = client_.call("calibrate.sweep", {{"etalon_spacing_ps", 0}});
    ASSERT_FALSE(badSpacing);
    EXPECT_EQ(badSpacing.error().code, ErrorCode::kInvalidParams);

    ASSERT_TRUE(client_.call("calibrate.dark", {{"frames", 8}}, milliseconds(60000)));
    auto before = client_.call("calibration.get");
    ASSERT_TRUE(before);
    EXPECT_TRUE((*before)["sweep"].is_null());

    auto measured = client_.call("calibrate.sweep", {{"frames", 4}}, milliseconds(120000));
    ASSERT_TRUE(measured) << measured.error().message << daemon_.output();
    expectWorldSweep(*measured);
    EXPECT_EQ((*measured)["frames"], 4);
    EXPECT_EQ((*measured)["etalon_spacing_ps"], 12.0);
    EXPECT_EQ((*measured)["pulse_offsets_ps"].size(), 4u);
    EXPECT_FALSE((*measured)["time"].get<std::string>().empty());

    auto shown = client_.call("calibration.get");
    ASSERT_TRUE(shown);
    expectWorldSweep((*shown)["sweep"]);
    EXPECT_FALSE((*shown)["sweep"]["stale"].get<bool>());

    ASSERT_TRUE(client_.call("camera.configure", {{"time_range_ps", 128}}, milliseconds(60000)));
    auto after = client_.call("calibration.get");
    ASSERT_TRUE(after);
    EXPECT_TRUE((*after)["sweep"]["stale"].get<bool>());
    EXPECT_NE((*after)["sweep"]["why_stale"].get<std::string>().find("calibrate.sweep"),
              std::string::npos);
}

// The world's sensor is the nominal one here; only the sweep differs. The start-up
// calibration runs (dark, gain, PSF, mask) but, with no etalon configured, not the sweep.
class SweepShot : public LabDaemonTest {
protected:
    SweepShot() : LabDaemonTest(distortedWorld(false), true) {}
};

TEST_F(SweepShot, SlowOmegaNeedsTheMeasuredTimeAxis) {
    auto shown = client_.call("calibration.get");
    ASSERT_TRUE(shown);
    EXPECT_TRUE((*shown)["sweep"].is_null()) << "no etalon configured: none at start-up";
    auto noEtalon = client_.call("calibrate.sweep", Json::object(), milliseconds(60000));
    ASSERT_FALSE(noEtalon);
    EXPECT_EQ(noEtalon.error().code, ErrorCode::kInvalidParams) << noEtalon.error().message;

    constexpr double kDelayFs = 100;
    const double theory = theoryOmega(kDelayFs);
    auto nominal = client_.call("shot.acquire", {{"delay_fs", kDelayFs}}, milliseconds(300000));
    ASSERT_TRUE(nominal) << nominal.error().message << daemon_.output();
    const Json& n = (*nominal)["analysis"];
    EXPECT_TRUE(hasWarning(*nominal, "no sweep calibration")) << n.dump();
    EXPECT_EQ(n["time_axis"]["source"], "nominal");
    EXPECT_TRUE(n["omega_syst_deg_per_ps"].is_null());

    auto measured = client_.call("calibrate.sweep", {{"etalon_spacing_ps", 12}, {"frames", 4}},
                                 milliseconds(120000));
    ASSERT_TRUE(measured) << measured.error().message;
    auto calibrated = client_.call("shot.acquire", {{"delay_fs", kDelayFs}, {"save", false}},
                                   milliseconds(300000));
    ASSERT_TRUE(calibrated) << calibrated.error().message;
    const Json& c = (*calibrated)["analysis"];
    EXPECT_FALSE(hasWarning(*calibrated, "sweep calibration")) << c.dump();
    EXPECT_EQ(c["time_axis"]["source"], "calibrate.sweep");

    const double without = n["omega_deg_per_ps"].is_number()
                               ? (n["omega_deg_per_ps"].get<double>() - theory) / theory
                               : std::nan("");
    const double with = (c["omega_deg_per_ps"].get<double>() - theory) / theory;
    const double fitWithout = n["fit_omega_deg_per_ps"].is_number()
                                  ? (n["fit_omega_deg_per_ps"].get<double>() - theory) / theory
                                  : std::nan("");
    std::printf("[ sweep shot ] δt %.0f fs, theory %.4f °/ps: nominal axis %+.3f %% (method %s; "
                "its fit %+.3f %%, χ² %.3f), calibrated axis %+.3f %% ± %.3f %% (syst %.4f °/ps)\n",
                kDelayFs, theory, 100 * without, n["method"].get<std::string>().c_str(),
                100 * fitWithout, n["fit"]["reduced_chi2"].get<double>(), 100 * with,
                100 * c["omega_stderr_deg_per_ps"].get<double>() / theory,
                c["omega_syst_deg_per_ps"].get<double>());
    EXPECT_EQ(c["method"], "model-fit") << c.dump();
    EXPECT_LT(std::abs(with), 0.01) << c.dump();
    EXPECT_GT(c["omega_syst_deg_per_ps"].get<double>(), 0.0);
    EXPECT_LT(c["omega_syst_deg_per_ps"].get<double>(), 0.002 * std::abs(theory));
    // Without the axis the shot is either not a trusted fit or visibly off (the speed error
    // alone is 3 %).
    EXPECT_TRUE(n["method"] != "model-fit" || std::abs(without) > 0.02) << n.dump();

    // The very frame the nominal axis could not read, analysed again with the measured one.
    auto again = client_.call("recon.run", {{"shot_id", (*nominal)["shot_id"]}},
                              milliseconds(300000));
    ASSERT_TRUE(again) << again.error().message;
    const Json& r = (*again)["analysis"];
    EXPECT_EQ(r["time_axis"]["source"], "calibrate.sweep") << r.dump();
    EXPECT_EQ(r["method"], "model-fit") << r.dump();
    const double reread = (r["omega_deg_per_ps"].get<double>() - theory) / theory;
    std::printf("[ sweep shot ] the nominal shot's frame with the measured axis: %+.3f %% (χ² %.3f)\n",
                100 * reread, r["fit"]["reduced_chi2"].get<double>());
    EXPECT_LT(std::abs(reread), 0.01) << r.dump();
}

class StartupSweep : public LabDaemonTest {
protected:
    StartupSweep() : LabDaemonTest(distortedWorld(true), true) {}
};

TEST_F(StartupSweep, TheStartUpCalibrationMeasuresTheSweep) {
    auto shown = client_.call("calibration.get");
    ASSERT_TRUE(shown);
    expectWorldSweep((*shown)["sweep"]);
    EXPECT_EQ((*shown)["sweep"]["frames"], 3);
    EXPECT_FALSE((*shown)["sweep"]["stale"].get<bool>());
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test

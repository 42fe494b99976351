// calibrate.mask on a simulated lab whose DMD is turned by 0.5° and magnified by 1.01 (the
// daemon is not told): the start-up calibration's affine registration finds both, calibration.get
// shows them, shots with the calibrated mask are within 1 % of theory, and one with the nominal
// mask (the calibration gone stale under a new pattern) is visibly worse or untrusted.
#include <cmath>
#include <cstdio>
#include <string>

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr double kRotationDeg = 0.5;
constexpr double kMagnification = 1.01;

Json turnedDmd() {
    return {
        {"sim",
         {{"world", {{"dmd_rotation_deg", kRotationDeg}, {"dmd_magnification", kMagnification}}}}}};
}

// Ω from eqs. 5-7 through core, independent of the daemon's path.
double theoryOmega(int l1, int l2, double delayFs) {
    auto t = core::rotationTheory({l1, l2, units::psToSeconds(40), units::fsToSeconds(48)},
                                  units::fsToSeconds(delayFs), 2e-12);
    return t ? units::radPerSecondToDegPerPs(t->omega) : std::nan("");
}

bool hasWarning(const Json& analysis, const std::string& part) {
    for (const auto& w : analysis["warnings"]) {
        if (w.get<std::string>().find(part) != std::string::npos) return true;
    }
    return false;
}

struct Outcome {
    double error = 0;  // relative, signed
    bool trusted = false;
    double chi2 = 0;
    bool nominalMask = false;  // the shot says it used the nominal mask
};

Outcome shot(RpcClient& client, int l1, int l2, double delayFs, const char* what) {
    auto s =
        client.call("shot.acquire", {{"delay_fs", delayFs}, {"save", false}}, milliseconds(300000));
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    if (!s) return {1.0, false, 0};
    const Json& a = (*s)["analysis"];
    const double theory = theoryOmega(l1, l2, delayFs);
    Outcome o;
    // The fit's value whether or not it is trusted: what a nominal mask does to it.
    const Json& fitted =
        a["fit_omega_deg_per_ps"].is_number() ? a["fit_omega_deg_per_ps"] : a["omega_deg_per_ps"];
    o.error = (fitted.get<double>() - theory) / std::abs(theory);
    o.trusted = a["method"] == "model-fit";
    o.nominalMask = hasWarning(a, "no current mask calibration");
    o.chi2 = a["fit"]["reduced_chi2"].is_number() ? a["fit"]["reduced_chi2"].get<double>() : NAN;
    std::printf(
        "%s: l=(%d,%d) δt %+.0f fs, fitted Ω error %+.3f %%, method %s, reduced χ² (ROI) %.3f, "
        "reported Ω %.4f vs "
        "theory %.4f °/ps\n",
        what, l1, l2, delayFs, 100 * o.error, a["method"].get<std::string>().c_str(), o.chi2,
        a["omega_deg_per_ps"].get<double>(), theory);
    return o;
}

class CalibrationMaskAffine : public LabDaemonTest {
protected:
    CalibrationMaskAffine() : LabDaemonTest(turnedDmd(), true) {}
};

TEST_F(CalibrationMaskAffine, SlowRegistrationFindsTheTurnAndScaleAndShotsNeedIt) {
    auto shown = client_.call("calibration.get");
    ASSERT_TRUE(shown) << shown.error().message;
    const Json& mask = (*shown)["mask"];
    ASSERT_TRUE(mask.is_object()) << shown->dump() << daemon_.output();
    std::printf("calibrate.mask: %s\n", mask.dump().c_str());
    EXPECT_EQ(mask["registration"], "affine") << mask.dump();
    // Within a tenth of the world's turn and of its scale's departure from 1.
    EXPECT_NEAR(mask["rotation_deg"].get<double>(), kRotationDeg, 0.1 * kRotationDeg);
    for (const auto& s : mask["scale"]) {
        EXPECT_NEAR(s.get<double>(), kMagnification, 0.1 * (kMagnification - 1)) << mask.dump();
    }
    // The world's registration error (x 0.2, y −0.15 px) is still the shift at the centre.
    EXPECT_NEAR(mask["shift_px"][0].get<double>(), -0.15, 0.05) << mask.dump();
    EXPECT_NEAR(mask["shift_px"][1].get<double>(), 0.2, 0.05) << mask.dump();
    EXPECT_GT(mask["rotation_stderr_deg"].get<double>(), 0.0);
    EXPECT_GT(mask["correlation_with_registered"].get<double>(), 0.95) << mask.dump();
    EXPECT_FALSE(mask["stale"].get<bool>());
    // 0.5° is an alignment to correct, not one to warn about; nor is the plain correlation
    // (≈ 0.16 under the turn) a sign of the wrong mask.
    EXPECT_TRUE(mask["warnings"].empty()) << mask.dump();

    // The paper's cases with the calibrated mask.
    struct Case {
        int l1, l2;
        double delayFs;
    };
    for (const Case c : {Case{1, -1, 30}, Case{1, -1, 100}, Case{2, -2, -40}, Case{2, -2, -80}}) {
        ASSERT_TRUE(client_.call("source.configure", {{"l1", c.l1}, {"l2", c.l2}}));
        const Outcome calibrated = shot(client_, c.l1, c.l2, c.delayFs, "calibrated mask");
        EXPECT_TRUE(calibrated.trusted);
        EXPECT_FALSE(calibrated.nominalMask);
        EXPECT_LT(std::abs(calibrated.error), 0.01);
    }
    ASSERT_TRUE(client_.call("source.configure", {{"l1", 1}, {"l2", -1}}));

    // Another pattern makes the calibration stale: the shot falls back to the nominal mask,
    // which knows nothing of the turn or the scale.
    ASSERT_TRUE(client_.call("dmd.load_mask", {{"seed", 8}}, milliseconds(60000)));
    auto stale = client_.call("calibration.get");
    ASSERT_TRUE(stale);
    ASSERT_TRUE((*stale)["mask"]["stale"].get<bool>());
    const Outcome nominal = shot(client_, 1, -1, 30, "nominal mask");
    EXPECT_TRUE(nominal.nominalMask);
    EXPECT_TRUE(!nominal.trusted || std::abs(nominal.error) > 0.03)
        << "the nominal mask gave a trusted Ω within 3 %: the calibration is not shown needed";
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test

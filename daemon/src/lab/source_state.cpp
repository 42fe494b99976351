#include <cup/core/units.h>
#include <cup/daemon/lab.h>

#include <cup/drivers/device_config_fields.h>

namespace cup::daemon {

core::LightSpringSource SourceState::core() const {
    return {l1, l2, units::psToSeconds(tauPs), units::fsToSeconds(tau0Fs)};
}

Json SourceState::toJson() const {
    return {{"l1", l1},
            {"l2", l2},
            {"tau_ps", tauPs},
            {"tau0_fs", tau0Fs},
            {"wavelength_nm", wavelengthNm},
            {"beam_radius_um", beamRadiusUm ? Json(*beamRadiusUm) : Json(nullptr)},
            {"petals", std::abs(l1 - l2)}};
}

Expected<SourceState> updateSource(const SourceState& base, const Json& json,
                                   const std::string& where) {
    if (json.is_null()) return base;
    auto opened = drivers::ConfigFields::open(
        json, where, {"l1", "l2", "tau_ps", "tau0_fs", "wavelength_nm", "beam_radius_um"});
    if (!opened) return fail(std::move(opened).error());
    const drivers::ConfigFields& f = *opened;
    SourceState s = base;
    CUP_TRY(f.read("l1", s.l1, -20, 20));
    CUP_TRY(f.read("l2", s.l2, -20, 20));
    CUP_TRY(f.read("tau_ps", s.tauPs, 1e-3, 1e6));
    CUP_TRY(f.read("tau0_fs", s.tau0Fs, 1e-3, 1e9));
    CUP_TRY(f.read("wavelength_nm", s.wavelengthNm, 100, 20000));
    if (f.has("beam_radius_um") && f.raw("beam_radius_um").is_null()) {
        s.beamRadiusUm.reset();
    } else {
        CUP_TRY(f.read("beam_radius_um", s.beamRadiusUm, 1e-3, 1e6));
    }
    if (s.l1 == s.l2) {
        return Error::invalidParams(f.field("l2"), "a charge different from l1",
                                    static_cast<std::int64_t>(s.l2),
                                    "l1 and l2 must differ: equal charges make no light spring "
                                    "(nothing rotates)");
    }
    if (auto valid = core::validate(s.core()); !valid) return fail(std::move(valid).error());
    return s;
}

}  // namespace cup::daemon

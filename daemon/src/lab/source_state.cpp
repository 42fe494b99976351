#include <cup/core/units.h>
#include <cup/daemon/lab.h>

#include "../util/json_fields.h"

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
    const JsonFields f(json, where);
    CUP_TRY(f.check({"l1", "l2", "tau_ps", "tau0_fs", "wavelength_nm", "beam_radius_um"}));
    SourceState s = base;
    if (f.has("l1")) CUP_ASSIGN(s.l1, f.integer("l1", -20, 20));
    if (f.has("l2")) CUP_ASSIGN(s.l2, f.integer("l2", -20, 20));
    if (f.has("tau_ps")) CUP_ASSIGN(s.tauPs, f.number("tau_ps", 1e-3, 1e6));
    if (f.has("tau0_fs")) CUP_ASSIGN(s.tau0Fs, f.number("tau0_fs", 1e-3, 1e9));
    if (f.has("wavelength_nm")) CUP_ASSIGN(s.wavelengthNm, f.number("wavelength_nm", 100, 20000));
    if (f.has("beam_radius_um")) {
        if (json.at("beam_radius_um").is_null()) {
            s.beamRadiusUm.reset();
        } else {
            CUP_ASSIGN(s.beamRadiusUm, f.number("beam_radius_um", 1e-3, 1e6));
        }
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

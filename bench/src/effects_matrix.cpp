#include "effects_matrix.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

namespace cup::bench {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kErrorTarget = 0.01;

// Magnitudes a working lab meets: a vortex plate and relay leave a few per cent of ellipticity
// per arm; scatter adds a per-cent-level wash; an MCP's gain varies by a few per cent over a
// beam's width; unequal arm lengths leave a fraction of a radian to a radian of curvature at
// the beam radius; a mode-locked oscillator's pulse is closer to sech² than to a Gaussian.
EffectLevel level(std::string effect, std::string magnitude,
                  std::function<void(sim::WorldConfig&)> apply) {
    return {std::move(effect), std::move(magnitude), std::move(apply)};
}

// Warnings quote their figures; these differ shot to shot while the finding is the same.
std::string withoutNumbers(const std::string& text) {
    std::string out;
    bool inNumber = false;
    for (std::size_t k = 0; k < text.size(); ++k) {
        const char c = text[k];
        const bool digit = c >= '0' && c <= '9';
        const bool partOfNumber = digit || (inNumber && (c == '.' || c == 'e')) ||
                                  (c == '-' && k + 1 < text.size() && text[k + 1] >= '0' &&
                                   text[k + 1] <= '9' && !inNumber);
        if (partOfNumber) {
            if (!inNumber) out += '#';
            inNumber = true;
        } else {
            inNumber = false;
            out += c;
        }
    }
    return out;
}

}  // namespace

const std::vector<EffectLevel>& effectLevels() {
    static const std::vector<EffectLevel> levels = {
        level("none", "-", [](sim::WorldConfig&) {}),
        level("arm_ellipticity", "[0.02, 0.04]",
              [](sim::WorldConfig& c) { c.source.armEllipticity = {0.02, 0.04}; }),
        level("arm_ellipticity", "[0.05, 0.10]",
              [](sim::WorldConfig& c) { c.source.armEllipticity = {0.05, 0.10}; }),
        level("background_gradient", "0.01",
              [](sim::WorldConfig& c) { c.optics.backgroundGradient = 0.01; }),
        level("background_gradient", "0.03",
              [](sim::WorldConfig& c) { c.optics.backgroundGradient = 0.03; }),
        level("mcp_gain_nonuniformity", "0.02",
              [](sim::WorldConfig& c) { c.sensor.mcpGainNonuniformity = 0.02; }),
        level("mcp_gain_nonuniformity", "0.05",
              [](sim::WorldConfig& c) { c.sensor.mcpGainNonuniformity = 0.05; }),
        level("wavefront_curvature_rad", "0.1",
              [](sim::WorldConfig& c) { c.source.wavefrontCurvature = 0.1; }),
        level("wavefront_curvature_rad", "0.3",
              [](sim::WorldConfig& c) { c.source.wavefrontCurvature = 0.3; }),
        {"envelope", "sech2, config",
         [](sim::WorldConfig& c) { c.source.envelope = sim::PulseEnvelope::kSech2; }, true},
        level("envelope", "sech2",
              [](sim::WorldConfig& c) { c.source.envelope = sim::PulseEnvelope::kSech2; }),
    };
    return levels;
}

Expected<std::vector<EffectRow>> runEffects(
    const EffectOptions& options,
    const std::function<void(const EffectRow&, const EffectShot&)>& progress) {
    if (options.seeds < 1 || options.seeds > 1000) {
        return Error::invalidParams("seeds", "1 to 1000", static_cast<std::int64_t>(options.seeds));
    }
    std::vector<const MatrixCase*> cases;
    for (const std::string& name : options.cases) {
        const auto& all = defaultMatrix();
        auto it = std::find_if(all.begin(), all.end(),
                               [&](const MatrixCase& c) { return c.name == name; });
        if (it == all.end()) {
            return Error::invalidParams("cases", "case names of the lightspring matrix", name);
        }
        cases.push_back(&*it);
    }
    for (const std::string& effect : options.effects) {
        const auto& all = effectLevels();
        if (std::none_of(all.begin(), all.end(),
                         [&](const EffectLevel& l) { return l.effect == effect; })) {
            return Error::invalidParams(
                "effects",
                "none, arm_ellipticity, background_gradient, mcp_gain_nonuniformity, "
                "wavefront_curvature_rad or envelope",
                effect);
        }
    }
    std::vector<const EffectLevel*> levels;
    const auto& all = effectLevels();
    for (std::size_t k = 0; k < all.size(); ++k) {
        const EffectLevel& l = all[k];
        const bool wanted = options.effects.empty() ||
                            std::find(options.effects.begin(), options.effects.end(), l.effect) !=
                                options.effects.end();
        const bool strongest = k + 1 == all.size() || all[k + 1].effect != l.effect;
        if (wanted && (!options.strongestOnly || strongest)) levels.push_back(&l);
    }

    std::vector<EffectRow> rows;
    for (const EffectLevel* l : levels) {
        EffectRow row;
        row.level = l;
        for (const MatrixCase* spec : cases) {
            for (int k = 0; k < options.seeds; ++k) {
                LightSpringOptions o = optionsFor(*spec, options.base);
                // The effect under test shapes the beam, not the case.
                o.ellipticity = options.base.ellipticity;
                o.seed = options.firstSeed + static_cast<std::uint64_t>(k);
                o.adjustWorld = l->apply;
                o.sech2Envelope = l->sech2InConfig;
                auto outcome = runLightSpringShot(o);
                if (!outcome) return fail(std::move(outcome).error());
                EffectShot s;
                s.caseName = spec->name;
                s.seed = o.seed;
                const double theory = outcome->theoryOmegaDegPerPs;
                const double fit = outcome->fitOmegaDegPerPs;
                s.fitRelativeError = std::isfinite(fit) ? (fit - theory) / std::abs(theory) : kNaN;
                s.trusted = outcome->method == "model-fit";
                s.outcome = std::move(*outcome);
                row.shots.push_back(std::move(s));
                if (progress) progress(row, row.shots.back());
            }
        }
        double sum = 0;
        for (const EffectShot& s : row.shots) {
            // A failed fit counts as the largest error there is, so that it cannot hide.
            const double e = std::isfinite(s.fitRelativeError)
                                 ? std::abs(s.fitRelativeError)
                                 : std::numeric_limits<double>::infinity();
            sum += e;
            row.errorAbsMax = std::max(row.errorAbsMax, e);
            if (s.trusted) {
                ++row.trusted;
                row.trustedErrorAbsMax = std::max(row.trustedErrorAbsMax, e);
            }
        }
        row.errorAbsMean = row.shots.empty() ? kNaN : sum / static_cast<double>(row.shots.size());
        row.violation = row.trustedErrorAbsMax > kErrorTarget;
        rows.push_back(std::move(row));
    }
    return rows;
}

std::string commonUntrustedWarning(const EffectRow& row) {
    std::map<std::string, int> counts;
    for (const EffectShot& s : row.shots) {
        if (s.trusted) continue;
        for (const std::string& w : s.outcome.warnings) {
            // The route summaries say only that the fit was not trusted; the fit's own
            // warnings say why.
            if (w.rfind("model fit: ", 0) == 0) ++counts[withoutNumbers(w.substr(11))];
        }
    }
    std::string best;
    int most = 0;
    for (const auto& [w, n] : counts) {
        if (n > most) {
            best = w;
            most = n;
        }
    }
    return best;
}

}  // namespace cup::bench

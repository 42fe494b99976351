#include "shot_summary.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "output.h"

namespace cup::cupctl {

namespace {

using nlohmann::json;

const json& field(const json& object, const char* key) {
    static const json missing;
    return object.is_object() && object.contains(key) ? object[key] : missing;
}

std::string percent(const json& fraction) {
    if (!fraction.is_number()) return "n/a";
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%+.2f %%", 100 * fraction.get<double>());
    return buffer;
}

std::string directionWords(const json& direction) {
    const std::string d = scalar(direction);
    if (d == "ccw") return "counter-clockwise (ccw)";
    if (d == "cw") return "clockwise (cw)";
    if (d == "still") return "still";
    return d;
}

std::string shape(const json& dims) {
    if (!dims.is_array() || dims.empty()) return "n/a";
    std::string s;
    for (const auto& d : dims) appendItem(s, "x", scalar(d));
    return s;
}

// Pads to `width` characters (not bytes: "±" is two), on the left when width > 0.
std::string pad(const std::string& text, int width) {
    std::size_t chars = 0;
    for (const char c : text) chars += (static_cast<unsigned char>(c) & 0xC0u) != 0x80u;
    const auto want = static_cast<std::size_t>(std::abs(width));
    if (chars >= want) return text;
    const std::string fill(want - chars, ' ');
    return width > 0 ? fill + text : text + fill;
}

void line(std::ostringstream& out, const char* label, const std::string& text) {
    char head[32];
    std::snprintf(head, sizeof head, "  %-16s", label);
    out << head << text << "\n";
}

std::string omegaText(const json& a) {
    std::string text = fixed(field(a, "omega_deg_per_ps"), 4);
    if (field(a, "omega_stderr_deg_per_ps").is_number()) {
        text += " ± " + fixed(field(a, "omega_stderr_deg_per_ps"), 4);
    }
    text += " deg/ps";
    if (field(a, "method").is_string()) text += " (" + scalar(field(a, "method")) + ")";
    return text;
}

std::string timingsText(const json& timings) {
    // The pipeline's order first, whatever else cupd reports after it, the total last.
    static const char* const kOrder[] = {"move",        "arm",     "readout",
                                         "reconstruct", "analyze", "save"};
    std::string text;
    auto add = [&text](const std::string& name, const json& ms) {
        appendItem(text, ", ", name + " " + fixed(ms, 0));
    };
    for (const char* name : kOrder) {
        if (timings.contains(name)) add(name, timings[name]);
    }
    for (const auto& [name, ms] : timings.items()) {
        bool known = name == "total";
        for (const char* k : kOrder) known = known || name == k;
        if (!known) add(name, ms);
    }
    text += " ms";
    if (timings.contains("total")) text += " (total " + fixed(timings["total"], 0) + " ms)";
    return text;
}

}  // namespace

std::string formatShotSummary(const json& s) {
    std::ostringstream out;
    out << "shot " << scalar(field(s, "shot_id"));
    if (field(s, "label").is_string() && !s["label"].get<std::string>().empty()) {
        out << " \"" << s["label"].get<std::string>() << "\"";
    }
    if (field(s, "time").is_string()) out << "  " << s["time"].get<std::string>();
    out << "\n";

    std::string delay = field(s, "delay_fs").is_number() ? number(s["delay_fs"]) + " fs" : "n/a";
    if (field(s, "stage_position_um").is_number()) {
        delay += " (stage at " + number(s["stage_position_um"]) + " um)";
    }
    line(out, "delay", delay);
    if (const json& src = field(s, "source"); src.is_object()) {
        line(out, "source",
             "l1=" + scalar(field(src, "l1")) + " l2=" + scalar(field(src, "l2")) + ", tau " +
                 number(field(src, "tau_ps")) + " ps, tau0 " + number(field(src, "tau0_fs")) +
                 " fs");
    }

    const json& a = field(s, "analysis");
    if (a.is_object() && a.contains("omega_deg_per_ps")) {
        line(out, "omega", omegaText(a));
        line(out, "theory",
             fixed(field(a, "theory_omega_deg_per_ps"), 4) + " deg/ps, relative error " +
                 percent(field(a, "relative_error")));
        const json& recon = field(a, "recon_omega_deg_per_ps");
        const json& theory = field(a, "theory_omega_deg_per_ps");
        if (recon.is_number()) {
            std::string text = fixed(recon, 4) + " deg/ps";
            if (theory.is_number() && theory.get<double>() != 0) {
                text += " (" +
                        percent(json((recon.get<double>() - theory.get<double>()) /
                                     std::abs(theory.get<double>()))) +
                        ")";
            }
            line(out, "recon route", text);
        }
        line(out, "pattern",
             scalar(field(a, "petals")) + " petals, " + directionWords(field(a, "direction")));
        if (const json& fit = field(a, "fit"); fit.is_object()) {
            line(out, "fit",
                 "reduced chi2 " + number(field(fit, "reduced_chi2"), 4) + ", " +
                     scalar(field(fit, "iterations")) + " iterations");
        }
    } else {
        line(out, "omega", "not analysed");
    }

    if (const json& raw = field(s, "raw"); raw.is_object()) {
        line(out, "raw",
             shape(field(raw, "shape")) + ", " + number(field(raw, "min")) + ".." +
                 number(field(raw, "max")) + " ADU (mean " + number(field(raw, "mean"), 5) + "), " +
                 scalar(field(raw, "saturated_pixels")) + " saturated pixels");
    }
    if (const json& r = field(s, "reconstruction"); r.is_object() && !r.empty()) {
        line(out, "reconstruction",
             scalar(field(r, "algorithm")) + ", " + scalar(field(r, "iterations")) +
                 " iterations, residual " + number(field(r, "residual"), 3) + ", cube " +
                 shape(field(r, "shape")) + ", " + number(field(r, "frame_interval_ps")) +
                 " ps per frame");
    }
    if (const json& t = field(s, "timings_ms"); t.is_object() && !t.empty()) {
        line(out, "timings", timingsText(t));
    }
    if (field(s, "file").is_string()) line(out, "file", s["file"].get<std::string>());
    if (a.is_object() && a.contains("warnings") && a["warnings"].is_array()) {
        for (const auto& w : a["warnings"]) line(out, "warning", scalar(w));
    }
    return out.str();
}

std::string formatShotTable(const json& summaries) {
    std::ostringstream out;
    auto row = [&out](const std::string& id, const std::string& time, const std::string& delay,
                      const std::string& omega, const std::string& theory, const std::string& error,
                      const std::string& label) {
        out << pad(id, -26) << " " << pad(time, -21) << " " << pad(delay, 10) << " "
            << pad(omega, 20) << " " << pad(theory, 9) << " " << pad(error, 9) << "  " << label
            << "\n";
    };
    row("SHOT", "TIME", "DELAY fs", "OMEGA deg/ps", "THEORY", "ERROR", "LABEL");
    if (!summaries.is_array()) return out.str();
    for (const auto& s : summaries) {
        const json& a = field(s, "analysis");
        std::string omega = fixed(field(a, "omega_deg_per_ps"), 4);
        if (field(a, "omega_stderr_deg_per_ps").is_number()) {
            omega += " ± " + fixed(a["omega_stderr_deg_per_ps"], 4);
        }
        row(scalar(field(s, "shot_id")), scalar(field(s, "time")), number(field(s, "delay_fs")),
            omega, fixed(field(a, "theory_omega_deg_per_ps"), 4),
            percent(field(a, "relative_error")),
            field(s, "label").is_string() ? s["label"].get<std::string>() : "");
    }
    return out.str();
}

bool isValidShotId(std::string_view id) {
    constexpr std::size_t kMaxIdLength = 128;
    // ASCII only, whatever the locale: std::isalnum could take more.
    const auto alnum = [](char c) {
        return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
    };
    if (id.empty() || id.size() > kMaxIdLength || !alnum(id.front())) return false;
    for (const char c : id) {
        if (!alnum(c) && c != '-' && c != '_') return false;
    }
    return true;
}

}  // namespace cup::cupctl

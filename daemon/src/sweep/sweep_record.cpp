#include "sweep_record.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <cup/proto/jsonrpc.h>

#include "../storage/atomic_file.h"

namespace cup::daemon::sweep {

namespace {

constexpr const char* kFormat = "cupd-sweep-1";
constexpr std::string_view kPrefix = "sweep-";
constexpr std::string_view kSuffix = ".json";

// NaN and infinities are not JSON: null, and back to NaN when read.
Json number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
double numberOr(const Json& j, const char* key) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>()
                                                  : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

std::size_t SweepRecord::okPoints() const {
    std::size_t n = 0;
    for (const auto& p : points) n += p.status == "ok" ? 1 : 0;
    return n;
}

std::string sweepFileName(const std::string& id) {
    return std::string(kPrefix) + id + std::string(kSuffix);
}

std::optional<std::string> sweepIdFromFileName(const std::string& name) {
    if (name.size() <= kPrefix.size() + kSuffix.size()) return std::nullopt;
    if (name.compare(0, kPrefix.size(), kPrefix) != 0) return std::nullopt;
    if (name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0) return std::nullopt;
    return name.substr(kPrefix.size(), name.size() - kPrefix.size() - kSuffix.size());
}

Json toJson(const PointRecord& p) {
    Json j{{"index", p.index},
           {"delay_fs", p.delayFs},
           {"status", p.status},
           {"shot_ids", p.shotIds},
           {"files", p.files},
           {"trusted", p.trusted},
           {"untrusted_shot_ids", p.untrustedShotIds},
           {"omega_deg_per_ps", number(p.omegaDegPerPs)},
           {"omega_stderr_deg_per_ps", number(p.omegaStderrDegPerPs)},
           {"theory_omega_deg_per_ps", number(p.theoryOmegaDegPerPs)},
           {"attempts", p.attempts},
           {"time", p.time}};
    if (!p.error.is_null()) j["error"] = p.error;
    return j;
}

Json toJson(const SweepRecord& r) {
    Json points = Json::array();
    for (const auto& p : r.points) points.push_back(toJson(p));
    return {{"format", kFormat},
            {"sweep_id", r.id},
            {"created", r.created},
            {"updated", r.updated},
            {"state", toString(r.state)},
            {"done_points", r.points.size()},
            {"ok_points", r.okPoints()},
            {"total_points", r.plan.delaysFs.size()},
            {"delays_fs", r.plan.delaysFs},
            {"shots_per_point", r.plan.shotsPerPoint},
            {"on_error", toString(r.plan.onError)},
            {"retries", r.plan.retries},
            {"request", r.request},
            {"shot_params", r.shotParams},
            {"source", r.source},
            {"frame_interval_ps", r.frameIntervalPs},
            {"points", points},
            {"fit", r.fit},
            {"fit_error", r.fitError.empty() ? Json(nullptr) : Json(r.fitError)},
            {"plot", r.plot.empty() ? Json(nullptr) : Json(r.plot)},
            {"error", r.error}};
}

Expected<SweepRecord> recordFromJson(const Json& j, const std::string& where) {
    // nlohmann throws on a wrong type: this is the boundary where that becomes an Error.
    try {
        if (!j.is_object() || j.value("format", std::string()) != kFormat) {
            return Error::invalidParams(where, std::string("a ") + kFormat + " record",
                                        j.is_object() ? j.value("format", std::string("no format")) : std::string("not an object"));
        }
        SweepRecord r;
        r.id = j.at("sweep_id").get<std::string>();
        r.created = j.at("created").get<std::string>();
        r.updated = j.value("updated", r.created);
        const auto state = stateFromString(j.at("state").get<std::string>());
        if (!state) return Error::invalidParams(where + ".state", "a sweep state", j.at("state").dump());
        r.state = *state;
        r.request = j.value("request", Json::object());
        r.plan.delaysFs = j.at("delays_fs").get<std::vector<double>>();
        r.plan.shotsPerPoint = j.at("shots_per_point").get<int>();
        const auto policy = onErrorFromString(j.at("on_error").get<std::string>());
        if (!policy) return Error::invalidParams(where + ".on_error", "abort, retry or skip", j.at("on_error").dump());
        r.plan.onError = *policy;
        r.plan.retries = j.value("retries", 0);
        r.shotParams = j.value("shot_params", Json::object());
        r.source = j.value("source", Json::object());
        r.frameIntervalPs = j.value("frame_interval_ps", 2.0);
        for (const Json& p : j.at("points")) {
            PointRecord point;
            point.index = p.at("index").get<std::size_t>();
            point.delayFs = p.at("delay_fs").get<double>();
            point.status = p.at("status").get<std::string>();
            point.shotIds = p.value("shot_ids", std::vector<std::string>{});
            point.files = p.value("files", std::vector<std::string>{});
            point.trusted = p.value("trusted", true);  // records before the field: as fitted then
            point.untrustedShotIds = p.value("untrusted_shot_ids", std::vector<std::string>{});
            point.omegaDegPerPs = numberOr(p, "omega_deg_per_ps");
            point.omegaStderrDegPerPs = numberOr(p, "omega_stderr_deg_per_ps");
            point.theoryOmegaDegPerPs = numberOr(p, "theory_omega_deg_per_ps");
            point.attempts = p.value("attempts", 1);
            point.time = p.value("time", std::string());
            if (p.contains("error")) point.error = p["error"];
            if (point.index != r.points.size()) {
                return Error::invalidParams(where + ".points", "points in order 0, 1, 2, …",
                                            static_cast<std::int64_t>(point.index));
            }
            r.points.push_back(std::move(point));
        }
        if (r.points.size() > r.plan.delaysFs.size()) {
            return Error::invalidParams(where + ".points", "no more points than delays_fs",
                                        static_cast<std::int64_t>(r.points.size()));
        }
        r.fit = j.value("fit", Json());
        if (j.contains("fit_error") && j["fit_error"].is_string()) r.fitError = j["fit_error"];
        if (j.contains("plot") && j["plot"].is_string()) r.plot = j["plot"];
        r.error = j.value("error", Json());
        return r;
    } catch (const Json::exception& e) {
        return Error::invalidParams(where, "a complete sweep record", std::string(e.what()));
    }
}

Status saveRecord(const std::filesystem::path& dir, const SweepRecord& record) {
    const std::string text = proto::toText(toJson(record), 1) + "\n";
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(text.data());
    return storage::writeFileAtomically(dir / sweepFileName(record.id), {bytes, text.size()}, true);
}

Expected<SweepRecord> loadRecord(const std::filesystem::path& file) {
    std::ifstream in(file);
    if (!in) return Error::notFound("sweep file", "cannot read " + file.string());
    std::stringstream text;
    text << in.rdbuf();
    Json j = Json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) {
        return Error::invalidParams(file.string(), "a JSON sweep record", std::string("unparsable text"));
    }
    return recordFromJson(j, file.string());
}

}  // namespace cup::daemon::sweep

#pragma once
// A sweep as it is kept on disk, DATA_DIR/sweeps/sweep-<id>.json (API.md "Files"): the request,
// the plan, the source, every completed point (its shots and files, Ω ± σ, theory, status) and
// the fit. Rewritten atomically (temporary file, fsync, rename) after every point, before its
// sweep.point event, so that whatever a client was told is on disk and a crash leaves the
// previous version whole. Value types and free functions; thread-compatible.

#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

#include "sweep_plan.h"
#include "sweep_state.h"

namespace cup::daemon::sweep {

struct PointRecord {
    std::size_t index = 0;
    double delayFs = 0;
    std::string status = "ok";  // ok | failed
    std::vector<std::string> shotIds;
    std::vector<std::string> files;
    // Shots whose analysis was untrusted: left out of Ω ± σ (sweep_points.h). With no trusted
    // shot the point is untrusted and left out of the fit.
    std::vector<std::string> untrustedShotIds;
    bool trusted = true;
    double omegaDegPerPs = std::numeric_limits<double>::quiet_NaN();  // NaN: not analysed
    double omegaStderrDegPerPs = std::numeric_limits<double>::quiet_NaN();
    double theoryOmegaDegPerPs = std::numeric_limits<double>::quiet_NaN();
    int attempts = 1;
    std::string time;
    Json error;  // the last failure, for a failed point (and for a retried one that came good)
};

struct SweepRecord {
    std::string id;
    std::string created;
    std::string updated;
    SweepState state = SweepState::kRunning;
    Json request = Json::object();  // sweep.start's params as given
    SweepPlan plan;
    Json shotParams = Json::object();  // the shot params each point's shots use
    Json source = Json::object();      // source.get at the start
    double frameIntervalPs = 2;
    std::vector<PointRecord> points;   // the completed points, in order
    Json fit;                          // null until ≥ 3 points are ok
    std::string fitError;              // why there is no fit, once there could be one
    std::string plot;                  // path of the Ω-vs-δt PNG, when drawn
    Json error;                        // what failed the sweep

    std::size_t okPoints() const;
    bool finished() const { return points.size() >= plan.delaysFs.size(); }
};

std::string sweepFileName(const std::string& id);  // "sweep-<id>.json"
// The id in such a name, or nullopt.
std::optional<std::string> sweepIdFromFileName(const std::string& name);

Json toJson(const PointRecord& point);
Json toJson(const SweepRecord& record);  // the file's content; sweep.get adds runtime fields
Expected<SweepRecord> recordFromJson(const Json& json, const std::string& where);

Status saveRecord(const std::filesystem::path& dir, const SweepRecord& record);
Expected<SweepRecord> loadRecord(const std::filesystem::path& file);

}  // namespace cup::daemon::sweep

#pragma once
// Shots on disk: one HDF5 file per shot under DATA_DIR/shots/ (the layout of API.md "Files",
// documented in the README), written to `<name>.h5.tmp` and renamed when complete, so that a
// file named *.h5 is always whole. The index of shots is rebuilt from the files at open(): shots
// survive a restart; a leftover *.tmp (a crash mid-write) is never listed and is reported once,
// at open (then moved aside to DATA_DIR/shots/incomplete/ so that it is not reported again).
//
//   /raw                 uint16  (rows × columns)  the sensor frame as read out
//   /mask                uint8   (H × W)           the mask the DMD showed (0/1)
//   /mask_calibrated     float32 (H × W)           the measured mask used, when there was one
//   /dark                float32 (rows × columns)  the dark frame subtracted, when there was one
//   /cube                float32 (B × H × W)       the reconstruction, when there was one
//   /analysis/times_ps   float64 (B)
//   /analysis/angles_deg float64 (B)
//   attributes of /: "summary" (the shot summary as JSON text), "shot_id", "time",
//     "software_version" (text), "device_settings", "reconstruction", "config" (JSON text each),
//     and every scalar summary field as an attribute of its own, nested objects flattened with
//     dots: "delay_fs", "label", "analysis.omega_deg_per_ps", "raw.max", "timings_ms.save"
//     (numbers as int64/float64, booleans as h5py's bool enum, text as text). All text is
//     variable-length UTF-8, which h5py reads as str.
// Every 2-D dataset is one chunk, /cube one chunk per frame, all deflated, multi-byte types
// shuffled first (read by any HDF5 reader; written by cupd with a fast deflate strategy, see
// src/storage/chunk_codec.h). The analysis arrays are small and stored plain.
// recon.run writes DATA_DIR/shots/<shot_id>.recon-<k>.h5 beside the shot (no /raw; attributes
// "recon_of" and "recon_index" added) and the index lists it under the shot, not as a shot:
// summary() and list() give each shot's "recons" (k, file, time, reconstruction, analysis).
//
// Thread-safe: the index has its own mutex; writes of different shots may run concurrently.
// Every HDF5 call in the process goes through one global mutex (the serial library is not
// thread-safe), held only while a file is built in memory or read, never during disk writes.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/raw_frame.h>

namespace cup::daemon {

struct ShotRecord {
    std::string shotId;
    nlohmann::json summary;  // API.md's shot summary; its "file" is filled in by save()
    core::RawFrame raw;
    std::vector<std::uint8_t> mask;  // H × W, 0/1
    std::size_t maskHeight = 0;
    std::size_t maskWidth = 0;
    std::optional<core::Image> calibratedMask;
    std::optional<core::Image> dark;
    std::optional<core::Cube> cube;
    std::vector<double> timesPs;
    std::vector<double> anglesDeg;
    nlohmann::json deviceSettings = nlohmann::json::object();
    nlohmann::json reconstruction = nlohmann::json::object();
    nlohmann::json effectiveConfig = nlohmann::json::object();
    std::string softwareVersion;
};

struct StoreOpenReport {
    std::size_t shots = 0;
    std::vector<std::string> incomplete;  // leftover temporary files found (and moved aside)
    std::vector<std::string> unreadable;  // *.h5 not readable as shots: "cannot read PATH: why"
    bool writable = true;                 // DATA_DIR/shots exists and this process may write it
    std::vector<std::string> problems;    // why not writable, a tmp that could not be moved, …
};

struct StoreOptions {
    // fsync each file (and its folder) before it counts as saved, so that a power cut cannot
    // leave a renamed but empty *.h5. Tests that write hundreds of files may turn it off.
    bool sync = true;
    // limits.shot_index_bytes: the summaries kept in memory for shot.get and shot.list; older
    // shots' summaries are read back from their files (0: all kept).
    std::size_t summaryBudgetBytes = 64u << 20;
};

class ShotStore {
public:
    // Creates DATA_DIR/shots if needed; an unwritable data dir is not fatal here (save() then
    // fails with a clear message) but is said in the report's log line. Only an empty path is
    // an error. Logs one line with the counts, and one warning per incomplete or unreadable file.
    static Expected<std::unique_ptr<ShotStore>> open(const std::filesystem::path& dataDir,
                                                     StoreOptions options = {});
    const StoreOpenReport& openReport() const;
    const std::filesystem::path& dataDir() const;

    // A fresh id, unique in this store, sortable by time: "20261213-120102-0007".
    std::string newShotId();

    // Writes the file (tmp + rename) and adds it to the index; returns the file's path. A full
    // disk or unwritable dir is an internal error whose message names the path and the cause;
    // nothing half-written is left under a *.h5 name. An empty shotId gets newShotId(); an id is
    // letters, digits, '-' and '_' (invalid_params otherwise), and one already stored is
    // invalid_state. summary's "shot_id" and "file" are set here, "time" if it is missing.
    Expected<std::filesystem::path> save(ShotRecord record);
    // The summary shot.get and shot.list serve for a shot saved by this daemon, replaced by the
    // one completed after its file was written (its save time); the file keeps its own copy.
    // False when there is no such shot.
    bool amendSummary(const std::string& shotId, nlohmann::json summary);
    // recon.run's result: a reconstruction of an existing shot, saved beside it.
    Expected<std::filesystem::path> saveReconstruction(const std::string& shotId,
                                                       ShotRecord record);

    // not_found if none. Reads the shot's file when the index let its summary go.
    Expected<nlohmann::json> summary(const std::string& shotId) const;
    bool contains(const std::string& shotId) const;  // from memory only
    // Newest first; `before`: only shots older than that id; limit 0: all of them.
    std::vector<nlohmann::json> list(std::size_t limit,
                                     const std::optional<std::string>& before = std::nullopt) const;
    std::size_t size() const;

    // Reads a stored shot back (raw, mask, calibrated mask, dark, cube, analysis arrays);
    // not_found for an unknown id, internal error naming the file for a damaged one.
    Expected<ShotRecord> load(const std::string& shotId) const;
    // Reads reconstruction k (1, 2, …) of a shot back; not_found if there is none.
    Expected<ShotRecord> loadReconstruction(const std::string& shotId, std::size_t k) const;

    struct Impl;
    ~ShotStore();

private:
    explicit ShotStore(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace cup::daemon

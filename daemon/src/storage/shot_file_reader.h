#pragma once
// Reads shot files back: the summary alone (for the index, at open) or everything (load).
// A file that is not a readable shot (truncated, not HDF5, no summary) is an internal error
// that names the file and what is wrong; never a crash. Thread-safe (takes the HDF5 lock).

#include <filesystem>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>
#include <cup/daemon/shot_store.h>

namespace cup::daemon::storage {

Expected<nlohmann::json> readShotSummary(const std::filesystem::path& file);
Expected<ShotRecord> readShotFile(const std::filesystem::path& file);

}  // namespace cup::daemon::storage

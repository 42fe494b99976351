#pragma once
// What ShotStore::open finds in DATA_DIR/shots: the index rebuilt from the files, and the report.
// Leftover *.tmp files (a crash mid-write) are moved to DATA_DIR/shots/incomplete/ so that they
// are reported at this start and not at every later one. Not thread-safe: runs before the store
// exists.

#include <filesystem>
#include <string>
#include <vector>

#include <cup/daemon/shot_store.h>

#include "shot_index.h"

namespace cup::daemon::storage {

inline constexpr const char* kIncompleteFolder = "incomplete";

struct ScannedShots {
    StoreOpenReport report;
    ShotIndex index;
    std::vector<std::string> ids;  // every id seen (shots, reconstructions, leftovers)
};

ScannedShots scanShotsFolder(const std::filesystem::path& shotsDir);

}  // namespace cup::daemon::storage

#pragma once
// Shot ids and the names of the files in DATA_DIR/shots/.
//   <id>.h5            a shot
//   <id>.recon-<k>.h5  reconstruction k (1, 2, …) of that shot
//   <anything>.tmp     a file being written, or left by a crash
// An id is letters, digits, '-' and '_' (no '.'), so that these never read two ways.

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>

namespace cup::daemon::storage {

bool isValidShotId(std::string_view id);

std::string shotFileName(const std::string& shotId);
std::string reconFileName(const std::string& shotId, std::size_t k);

enum class FileKind { kShot, kRecon, kIncomplete, kBadName, kOther };
struct ClassifiedName {
    FileKind kind = FileKind::kOther;
    std::string shotId;  // kShot, kRecon
    std::size_t recon = 0;
};
// kBadName: ends in .h5 but names no valid id; kOther: not ours (README, notes), left alone.
ClassifiedName classifyFileName(const std::string& name);

// "20261213-120102-0007": UTC second, then a sequence number within it. Each id sorts after
// every id it has issued or observed, even if the clock steps back or a second holds more than
// 9999 shots (the stamp then runs ahead of the clock). Not thread-safe: the store guards it.
class ShotIdGenerator {
public:
    void observe(const std::string& id);  // an id already on disk
    std::string next(std::chrono::system_clock::time_point now);

private:
    std::string lastStamp_;  // "YYYYMMDD-HHMMSS"
    int lastSequence_ = 0;
};

}  // namespace cup::daemon::storage

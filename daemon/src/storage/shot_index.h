#pragma once
// The in-memory index of the shots on disk: id → file, summary, and its reconstructions.
// Ordered by id, which is ordered by time. Not thread-safe: ShotStore's mutex guards it.

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace cup::daemon::storage {

struct ReconEntry {
    std::size_t k = 0;
    std::filesystem::path file;
    nlohmann::json summary;
};

struct ShotEntry {
    std::filesystem::path file;
    nlohmann::json summary;
    std::vector<ReconEntry> recons;  // ascending k
};

class ShotIndex {
public:
    bool contains(const std::string& shotId) const { return shots_.count(shotId) != 0; }
    const ShotEntry* find(const std::string& shotId) const;
    std::size_t size() const { return shots_.size(); }

    void addShot(const std::string& shotId, ShotEntry entry);
    // False when there is no such shot.
    bool addRecon(const std::string& shotId, ReconEntry recon);
    std::size_t lastRecon(const std::string& shotId) const;  // 0: none

    // The summary as the API serves it: the stored one with "file" and "recons".
    nlohmann::json describe(const std::string& shotId) const;  // null if absent
    std::vector<nlohmann::json> list(std::size_t limit,
                                     const std::optional<std::string>& before) const;

private:
    nlohmann::json describe(const ShotEntry& entry) const;
    std::map<std::string, ShotEntry> shots_;
};

}  // namespace cup::daemon::storage

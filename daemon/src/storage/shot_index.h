#pragma once
// The in-memory index of the shots on disk: id → file, summary, and its reconstructions.
// Ordered by id, which is ordered by time. The summaries it holds are bounded in bytes
// (limits.shot_index_bytes): past the budget the oldest shots keep only their files, and
// describe() leaves their summaries to be read back from those files (ShotStore does, off
// its lock). Not thread-safe: ShotStore's mutex guards it.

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
    nlohmann::json summary;          // null once let go (summaryHeld false)
    std::vector<ReconEntry> recons;  // ascending k; their summaries go with the shot's
    bool summaryHeld = true;
    std::size_t summaryBytes = 0;  // of the summaries held, as JSON text
};

class ShotIndex {
public:
    // 0: no budget. The newest shot's summary is let go too when it alone exceeds the budget.
    void setSummaryBudget(std::size_t bytes);
    std::size_t heldSummaryBytes() const { return heldBytes_; }

    bool contains(const std::string& shotId) const { return shots_.count(shotId) != 0; }
    const ShotEntry* find(const std::string& shotId) const;
    std::size_t size() const { return shots_.size(); }

    void addShot(const std::string& shotId, ShotEntry entry);
    // False when there is no such shot.
    bool replaceSummary(const std::string& shotId, nlohmann::json summary);
    // False when there is no such shot.
    bool addRecon(const std::string& shotId, ReconEntry recon);
    std::size_t lastRecon(const std::string& shotId) const;  // 0: none

    // The summary as the API serves it: the stored one with "file" and "recons". For an entry
    // whose summaries were let go, the caller reads them back into a copy first.
    static nlohmann::json describe(const ShotEntry& entry);
    // The entries newest first (`before`: older than that id; limit 0: all), as copies.
    std::vector<ShotEntry> newest(std::size_t limit, const std::optional<std::string>& before) const;

private:
    void hold(ShotEntry& entry);     // counts its summaries against the budget
    void letGo(ShotEntry& entry);    // drops them, keeping the files
    void enforceBudget();

    std::map<std::string, ShotEntry> shots_;
    std::size_t budget_ = 0;
    std::size_t heldBytes_ = 0;
    // Every entry whose id sorts before this one has let its summaries go (oldest go first).
    std::string heldFrom_;
};

}  // namespace cup::daemon::storage

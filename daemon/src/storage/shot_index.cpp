#include "shot_index.h"

#include <algorithm>

namespace cup::daemon::storage {

const ShotEntry* ShotIndex::find(const std::string& shotId) const {
    const auto it = shots_.find(shotId);
    return it == shots_.end() ? nullptr : &it->second;
}

namespace {

std::size_t textBytes(const nlohmann::json& j) { return j.is_null() ? 0 : j.dump().size(); }

}  // namespace

void ShotIndex::setSummaryBudget(std::size_t bytes) {
    budget_ = bytes;
    enforceBudget();
}

void ShotIndex::hold(ShotEntry& entry) {
    entry.summaryBytes = textBytes(entry.summary);
    for (const auto& r : entry.recons) entry.summaryBytes += textBytes(r.summary);
    entry.summaryHeld = true;
    heldBytes_ += entry.summaryBytes;
}

void ShotIndex::letGo(ShotEntry& entry) {
    if (!entry.summaryHeld) return;
    heldBytes_ -= entry.summaryBytes;
    entry.summaryBytes = 0;
    entry.summaryHeld = false;
    entry.summary = nullptr;
    for (auto& r : entry.recons) r.summary = nullptr;
}

void ShotIndex::enforceBudget() {
    if (budget_ == 0 || heldBytes_ <= budget_) return;
    auto it = shots_.lower_bound(heldFrom_);
    while (heldBytes_ > budget_ && it != shots_.end()) {
        letGo(it->second);
        ++it;
    }
    // Past the newest id: everything is let go, and so is any shot added later that is older.
    heldFrom_ = it != shots_.end() ? it->first : shots_.rbegin()->first + '\x7f';
}

void ShotIndex::addShot(const std::string& shotId, ShotEntry entry) {
    if (auto old = shots_.find(shotId); old != shots_.end()) letGo(old->second);
    ShotEntry& placed = shots_[shotId] = std::move(entry);
    placed.summaryHeld = false;
    // Older than what is held already (a scan finds files in any order): let go at once, so
    // that the held entries stay the newest ones.
    if (budget_ != 0 && shotId < heldFrom_) {
        placed.summary = nullptr;
        for (auto& r : placed.recons) r.summary = nullptr;
        return;
    }
    hold(placed);
    enforceBudget();
}

bool ShotIndex::replaceSummary(const std::string& shotId, nlohmann::json summary) {
    const auto it = shots_.find(shotId);
    if (it == shots_.end()) return false;
    ShotEntry& entry = it->second;
    if (!entry.summaryHeld) return true;  // it lives in its file
    heldBytes_ -= entry.summaryBytes;
    entry.summary = std::move(summary);
    hold(entry);
    enforceBudget();
    return true;
}

bool ShotIndex::addRecon(const std::string& shotId, ReconEntry recon) {
    const auto it = shots_.find(shotId);
    if (it == shots_.end()) return false;
    ShotEntry& entry = it->second;
    if (!entry.summaryHeld) {
        recon.summary = nullptr;  // read back from its file with the shot's
    } else {
        const std::size_t bytes = textBytes(recon.summary);
        entry.summaryBytes += bytes;
        heldBytes_ += bytes;
    }
    auto& recons = entry.recons;
    const auto at = std::lower_bound(recons.begin(), recons.end(), recon.k,
                                     [](const ReconEntry& r, std::size_t k) { return r.k < k; });
    if (at != recons.end() && at->k == recon.k) {
        if (entry.summaryHeld) {
            const std::size_t replaced = textBytes(at->summary);
            entry.summaryBytes -= replaced;
            heldBytes_ -= replaced;
        }
        *at = std::move(recon);
    } else {
        recons.insert(at, std::move(recon));
    }
    enforceBudget();
    return true;
}

std::size_t ShotIndex::lastRecon(const std::string& shotId) const {
    const ShotEntry* entry = find(shotId);
    return entry == nullptr || entry->recons.empty() ? 0 : entry->recons.back().k;
}

nlohmann::json ShotIndex::describe(const ShotEntry& entry) {
    nlohmann::json out = entry.summary;
    out["file"] = entry.file.string();
    auto recons = nlohmann::json::array();
    for (const auto& r : entry.recons) {
        nlohmann::json item = {{"k", r.k}, {"file", r.file.string()}};
        for (const char* key : {"time", "reconstruction", "analysis"}) {
            if (r.summary.contains(key)) item[key] = r.summary.at(key);
        }
        recons.push_back(std::move(item));
    }
    out["recons"] = std::move(recons);
    return out;
}

std::vector<ShotEntry> ShotIndex::newest(std::size_t limit,
                                         const std::optional<std::string>& before) const {
    std::vector<ShotEntry> out;
    auto end = before ? shots_.lower_bound(*before) : shots_.end();
    for (auto it = std::make_reverse_iterator(end); it != shots_.rend(); ++it) {
        if (limit != 0 && out.size() >= limit) break;
        out.push_back(it->second);
    }
    return out;
}

}  // namespace cup::daemon::storage

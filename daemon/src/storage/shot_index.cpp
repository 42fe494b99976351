#include "shot_index.h"

#include <algorithm>

namespace cup::daemon::storage {

const ShotEntry* ShotIndex::find(const std::string& shotId) const {
    const auto it = shots_.find(shotId);
    return it == shots_.end() ? nullptr : &it->second;
}

void ShotIndex::addShot(const std::string& shotId, ShotEntry entry) {
    shots_[shotId] = std::move(entry);
}

bool ShotIndex::addRecon(const std::string& shotId, ReconEntry recon) {
    const auto it = shots_.find(shotId);
    if (it == shots_.end()) return false;
    auto& recons = it->second.recons;
    const auto at = std::lower_bound(recons.begin(), recons.end(), recon.k,
                                     [](const ReconEntry& r, std::size_t k) { return r.k < k; });
    if (at != recons.end() && at->k == recon.k) {
        *at = std::move(recon);
    } else {
        recons.insert(at, std::move(recon));
    }
    return true;
}

std::size_t ShotIndex::lastRecon(const std::string& shotId) const {
    const ShotEntry* entry = find(shotId);
    return entry == nullptr || entry->recons.empty() ? 0 : entry->recons.back().k;
}

nlohmann::json ShotIndex::describe(const ShotEntry& entry) const {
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

nlohmann::json ShotIndex::describe(const std::string& shotId) const {
    const ShotEntry* entry = find(shotId);
    return entry == nullptr ? nlohmann::json() : describe(*entry);
}

std::vector<nlohmann::json> ShotIndex::list(std::size_t limit,
                                            const std::optional<std::string>& before) const {
    std::vector<nlohmann::json> out;
    auto end = before ? shots_.lower_bound(*before) : shots_.end();
    for (auto it = std::make_reverse_iterator(end); it != shots_.rend(); ++it) {
        if (limit != 0 && out.size() >= limit) break;
        out.push_back(describe(it->second));
    }
    return out;
}

}  // namespace cup::daemon::storage

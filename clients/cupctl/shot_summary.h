#pragma once
// A shot summary (API.md, shot.acquire) as a person reads it: Ω with its standard error against
// theory, the relative error, how it was measured, and where the time went. Fields that are
// missing (a shot without reconstruction or analysis) or null are left out or shown as n/a.

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace cup::cupctl {

std::string formatShotSummary(const nlohmann::json& summary);
// One line per shot under a header, for `cupctl shots`.
std::string formatShotTable(const nlohmann::json& summaries);

// The daemon's rule for a shot id (daemon/src/storage/shot_id.cpp, isValidShotId): 1 to 128
// ASCII letters, digits, '-' and '_', the first a letter or digit. Checked here before a name
// from cupd becomes a file name (shot --show), so that no reply can point outside the folder.
bool isValidShotId(std::string_view id);

}  // namespace cup::cupctl

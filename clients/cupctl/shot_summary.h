#pragma once
// A shot summary (API.md, shot.acquire) as a person reads it: Ω with its standard error against
// theory, the relative error, how it was measured, and where the time went. Fields that are
// missing (a shot without reconstruction or analysis) or null are left out or shown as n/a.

#include <string>

#include <nlohmann/json.hpp>

namespace cup::cupctl {

std::string formatShotSummary(const nlohmann::json& summary);
// One line per shot under a header, for `cupctl shots`.
std::string formatShotTable(const nlohmann::json& summaries);

}  // namespace cup::cupctl

#include "shot_id.h"

#include <cctype>
#include <charconv>
#include <cstdio>
#include <ctime>

namespace cup::daemon::storage {
namespace {

constexpr std::size_t kMaxIdLength = 128;
constexpr std::string_view kShotSuffix = ".h5";
constexpr std::string_view kReconMarker = ".recon-";
// Only a shot file left half-written counts as incomplete; a picture beside it (<id>.<item>.png)
// that a crash interrupted is redrawn on demand, so its leftover is not a lost shot.
constexpr std::string_view kTmpSuffix = ".h5.tmp";
constexpr int kMaxSequence = 9999;
constexpr std::size_t kStampLength = 15;  // YYYYMMDD-HHMMSS

bool endsWith(std::string_view s, std::string_view suffix) {
    return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

std::string formatStamp(std::time_t seconds) {
    std::tm utc{};
    gmtime_r(&seconds, &utc);
    char buffer[32];
    std::strftime(buffer, sizeof buffer, "%Y%m%d-%H%M%S", &utc);
    return buffer;
}

bool parseStamp(std::string_view stamp, std::time_t& seconds) {
    if (stamp.size() != kStampLength || stamp[8] != '-') return false;
    std::tm utc{};
    int fields[6] = {};
    const std::size_t offsets[6] = {0, 4, 6, 9, 11, 13};
    const std::size_t widths[6] = {4, 2, 2, 2, 2, 2};
    for (int f = 0; f < 6; ++f) {
        const char* begin = stamp.data() + offsets[f];
        const auto [end, ec] = std::from_chars(begin, begin + widths[f], fields[f]);
        if (ec != std::errc{} || end != begin + widths[f]) return false;
    }
    utc.tm_year = fields[0] - 1900;
    utc.tm_mon = fields[1] - 1;
    utc.tm_mday = fields[2];
    utc.tm_hour = fields[3];
    utc.tm_min = fields[4];
    utc.tm_sec = fields[5];
    seconds = timegm(&utc);
    return true;
}

std::string formatId(const std::string& stamp, int sequence) {
    char buffer[16];
    std::snprintf(buffer, sizeof buffer, "%04d", sequence);
    return stamp + "-" + buffer;
}

}  // namespace

bool isValidShotId(std::string_view id) {
    if (id.empty() || id.size() > kMaxIdLength) return false;
    if (std::isalnum(static_cast<unsigned char>(id.front())) == 0) return false;
    for (char c : id) {
        if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '-' && c != '_') return false;
    }
    return true;
}

std::string shotFileName(const std::string& shotId) { return shotId + std::string(kShotSuffix); }

std::string reconFileName(const std::string& shotId, std::size_t k) {
    return shotId + std::string(kReconMarker) + std::to_string(k) + std::string(kShotSuffix);
}

ClassifiedName classifyFileName(const std::string& name) {
    std::string_view view(name);
    if (endsWith(view, kTmpSuffix)) return {FileKind::kIncomplete, {}, 0};
    if (!endsWith(view, kShotSuffix)) return {FileKind::kOther, {}, 0};
    const std::string_view stem = view.substr(0, view.size() - kShotSuffix.size());
    const std::size_t marker = stem.find(kReconMarker);
    if (marker == std::string_view::npos) {
        if (!isValidShotId(stem)) return {FileKind::kBadName, {}, 0};
        return {FileKind::kShot, std::string(stem), 0};
    }
    const std::string_view id = stem.substr(0, marker);
    const std::string_view digits = stem.substr(marker + kReconMarker.size());
    std::size_t k = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), k);
    if (!isValidShotId(id) || digits.empty() || ec != std::errc{} ||
        end != digits.data() + digits.size() || k == 0) {
        return {FileKind::kBadName, {}, 0};
    }
    return {FileKind::kRecon, std::string(id), k};
}

void ShotIdGenerator::observe(const std::string& id) {
    // Only ids of our own form take part; an id a caller chose ("dark-run") sorts where it sorts.
    if (id.size() != kStampLength + 5 || id[kStampLength] != '-') return;
    std::time_t seconds = 0;
    if (!parseStamp(std::string_view(id).substr(0, kStampLength), seconds)) return;
    int sequence = 0;
    const char* begin = id.data() + kStampLength + 1;
    const auto [end, ec] = std::from_chars(begin, begin + 4, sequence);
    if (ec != std::errc{} || end != begin + 4) return;
    const std::string stamp = id.substr(0, kStampLength);
    if (stamp > lastStamp_ || (stamp == lastStamp_ && sequence > lastSequence_)) {
        lastStamp_ = stamp;
        lastSequence_ = sequence;
    }
}

std::string ShotIdGenerator::next(std::chrono::system_clock::time_point now) {
    const std::string stamp = formatStamp(std::chrono::system_clock::to_time_t(now));
    if (stamp > lastStamp_) {
        lastStamp_ = stamp;
        lastSequence_ = 1;
    } else if (lastSequence_ < kMaxSequence) {
        ++lastSequence_;
    } else {
        std::time_t seconds = 0;
        parseStamp(lastStamp_, seconds);
        lastStamp_ = formatStamp(seconds + 1);
        lastSequence_ = 1;
    }
    return formatId(lastStamp_, lastSequence_);
}

}  // namespace cup::daemon::storage

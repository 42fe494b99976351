#include <cup/daemon/shot_store.h>

#include <map>
#include <mutex>
#include <set>
#include <system_error>

#include <spdlog/spdlog.h>

#include <cup/daemon/event_bus.h>

#include "atomic_file.h"
#include "shot_file_reader.h"
#include "shot_file_writer.h"
#include "shot_id.h"
#include "shot_index.h"
#include "store_scan.h"

namespace cup::daemon {

namespace fs = std::filesystem;
using storage::ShotIndex;

struct ShotStore::Impl {
    fs::path dataDir;
    fs::path shotsDir;
    StoreOptions options;
    StoreOpenReport report;

    mutable std::mutex mutex;  // guards everything below
    ShotIndex index;
    storage::ShotIdGenerator ids;
    std::set<std::string> savingShots;               // ids being written now
    std::map<std::string, std::size_t> savingRecon;  // shot id → highest k being written
};

namespace {

void logReport(const fs::path& shotsDir, const StoreOpenReport& r) {
    spdlog::info("shot store {}: {} shots, {} incomplete moved aside, {} unreadable{}",
                 shotsDir.string(), r.shots, r.incomplete.size(), r.unreadable.size(),
                 r.writable ? "" : ", NOT WRITABLE: shots cannot be saved");
    for (const auto& f : r.incomplete) {
        spdlog::warn("shot store: {} was left half-written (a crash?); moved to {}/", f,
                     (shotsDir / storage::kIncompleteFolder).string());
    }
    for (const auto& u : r.unreadable) spdlog::warn("shot store: {}", u);
    for (const auto& p : r.problems) spdlog::warn("shot store: {}", p);
}

Status ensureFolder(const fs::path& folder, const fs::path& target) {
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (!ec) return ok();
    Error e = Error::internal("cannot save " + target.string() + ": creating " + folder.string() +
                              " failed: " + ec.message());
    e.data["path"] = target.string();
    e.data["cause"] = ec.message();
    return e;
}

// Fills in what the store owns in a summary: the id, the file, and the time if missing.
void stampSummary(nlohmann::json& summary, const std::string& shotId, const fs::path& file) {
    if (!summary.is_object()) summary = nlohmann::json::object();
    summary["shot_id"] = shotId;
    summary["file"] = file.string();
    if (!summary.contains("time") || !summary["time"].is_string()) summary["time"] = isoTimeNow();
    summary.erase("recons");  // the index's view, never stored
}

bool occupied(const fs::path& file) {
    std::error_code ec;
    return fs::exists(fs::symlink_status(file, ec));
}

Error unknownShot(const std::string& shotId) {
    Error e = Error::notFound("shot", "no shot " + shotId + " is stored (see shot.list)");
    e.data["shot_id"] = shotId;
    return e;
}

}  // namespace

ShotStore::ShotStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ShotStore::~ShotStore() = default;

Expected<std::unique_ptr<ShotStore>> ShotStore::open(const fs::path& dataDir,
                                                     StoreOptions options) {
    if (dataDir.empty()) {
        return Error::invalidParams("data_dir", "a directory path", std::string());
    }
    auto impl = std::make_unique<Impl>();
    impl->dataDir = fs::absolute(dataDir).lexically_normal();
    impl->shotsDir = impl->dataDir / "shots";
    impl->options = options;
    auto scanned = storage::scanShotsFolder(impl->shotsDir);
    impl->report = std::move(scanned.report);
    impl->index = std::move(scanned.index);
    impl->index.setSummaryBudget(options.summaryBudgetBytes);
    for (const auto& id : scanned.ids) impl->ids.observe(id);
    logReport(impl->shotsDir, impl->report);
    return std::unique_ptr<ShotStore>(new ShotStore(std::move(impl)));
}

const StoreOpenReport& ShotStore::openReport() const { return impl_->report; }
const fs::path& ShotStore::dataDir() const { return impl_->dataDir; }

std::string ShotStore::newShotId() {
    std::lock_guard lock(impl_->mutex);
    for (;;) {
        std::string id = impl_->ids.next(std::chrono::system_clock::now());
        // A caller may have saved under an id of this form itself, or a file that is not in
        // the index (unreadable) may hold the name; never hand those out.
        if (!impl_->index.contains(id) && impl_->savingShots.count(id) == 0 &&
            !occupied(impl_->shotsDir / storage::shotFileName(id))) {
            return id;
        }
    }
}

Expected<fs::path> ShotStore::save(ShotRecord record) {
    Impl& s = *impl_;
    if (record.shotId.empty()) record.shotId = newShotId();
    const std::string id = record.shotId;
    if (!storage::isValidShotId(id)) {
        return Error::invalidParams("shot_id", "letters, digits, '-' and '_' (at most 128)", id);
    }
    {
        std::lock_guard lock(s.mutex);
        if (s.index.contains(id) || s.savingShots.count(id) != 0 ||
            occupied(s.shotsDir / storage::shotFileName(id))) {
            Error e{ErrorCode::kInvalidState,
                    "shot " + id + " is already stored (or a file of that name is in the way)",
                    {}};
            e.data["shot_id"] = id;
            return e;
        }
        s.savingShots.insert(id);
        s.ids.observe(id);
    }
    // However this ends, the id is no longer being saved.
    struct Release {
        Impl& s;
        const std::string& id;
        ~Release() {
            std::lock_guard lock(s.mutex);
            s.savingShots.erase(id);
        }
    } release{s, id};

    const fs::path target = s.shotsDir / storage::shotFileName(id);
    stampSummary(record.summary, id, target);
    CUP_TRY(ensureFolder(s.shotsDir, target));
    auto image = storage::shotFileImage(record, std::nullopt, target);
    if (!image) return fail(std::move(image).error());
    CUP_TRY(storage::writeFileAtomically(target, *image, s.options.sync));

    std::lock_guard lock(s.mutex);
    s.index.addShot(id, storage::ShotEntry{target, std::move(record.summary), {}});
    return target;
}

bool ShotStore::amendSummary(const std::string& shotId, nlohmann::json summary) {
    Impl& s = *impl_;
    std::lock_guard lock(s.mutex);
    return s.index.replaceSummary(shotId, std::move(summary));
}

Expected<fs::path> ShotStore::saveReconstruction(const std::string& shotId, ShotRecord record) {
    Impl& s = *impl_;
    std::size_t k = 0;
    {
        std::lock_guard lock(s.mutex);
        if (!s.index.contains(shotId)) return unknownShot(shotId);
        k = std::max(s.index.lastRecon(shotId), s.savingRecon[shotId]) + 1;
        s.savingRecon[shotId] = k;
    }
    struct Release {
        Impl& s;
        const std::string& id;
        std::size_t k;
        ~Release() {
            std::lock_guard lock(s.mutex);
            const auto it = s.savingRecon.find(id);
            if (it != s.savingRecon.end() && it->second == k) s.savingRecon.erase(it);
        }
    } release{s, shotId, k};

    const fs::path target = s.shotsDir / storage::reconFileName(shotId, k);
    record.shotId = shotId;
    stampSummary(record.summary, shotId, target);
    CUP_TRY(ensureFolder(s.shotsDir, target));
    auto image = storage::shotFileImage(record, storage::ReconOf{shotId, k}, target);
    if (!image) return fail(std::move(image).error());
    CUP_TRY(storage::writeFileAtomically(target, *image, s.options.sync));

    std::lock_guard lock(s.mutex);
    s.index.addRecon(shotId, storage::ReconEntry{k, target, std::move(record.summary)});
    return target;
}

namespace {

// An entry whose summaries the index let go (its byte budget) gets them back from its files;
// a file that cannot be read any more is described by what the index still knows, and says so.
nlohmann::json describeFromFiles(storage::ShotEntry entry) {
    if (!entry.summaryHeld) {
        auto summary = storage::readShotSummary(entry.file);
        if (summary) {
            entry.summary = std::move(*summary);
        } else {
            entry.summary = {{"error", summary.error().message}};
        }
        for (auto& r : entry.recons) {
            if (auto s = storage::readShotSummary(r.file)) r.summary = std::move(*s);
        }
    }
    return ShotIndex::describe(entry);
}

}  // namespace

Expected<nlohmann::json> ShotStore::summary(const std::string& shotId) const {
    storage::ShotEntry entry;
    {
        std::lock_guard lock(impl_->mutex);
        const storage::ShotEntry* found = impl_->index.find(shotId);
        if (found == nullptr) return unknownShot(shotId);
        if (found->summaryHeld) return ShotIndex::describe(*found);
        entry = *found;
    }
    return describeFromFiles(std::move(entry));  // off the lock: it reads files
}

std::vector<nlohmann::json> ShotStore::list(std::size_t limit,
                                            const std::optional<std::string>& before) const {
    std::vector<storage::ShotEntry> entries;
    {
        std::lock_guard lock(impl_->mutex);
        entries = impl_->index.newest(limit, before);
    }
    std::vector<nlohmann::json> out;
    out.reserve(entries.size());
    for (auto& entry : entries) out.push_back(describeFromFiles(std::move(entry)));
    return out;
}

bool ShotStore::contains(const std::string& shotId) const {
    std::lock_guard lock(impl_->mutex);
    return impl_->index.contains(shotId);
}

std::size_t ShotStore::size() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->index.size();
}

namespace {

Expected<ShotRecord> loadFile(const fs::path& file, const std::string& shotId) {
    auto record = storage::readShotFile(file);
    if (!record) return record;
    record->shotId = shotId;
    if (record->summary.is_object()) {
        record->summary["shot_id"] = shotId;
        record->summary["file"] = file.string();
    }
    return record;
}

}  // namespace

Expected<ShotRecord> ShotStore::load(const std::string& shotId) const {
    fs::path file;
    {
        std::lock_guard lock(impl_->mutex);
        const storage::ShotEntry* entry = impl_->index.find(shotId);
        if (entry == nullptr) return unknownShot(shotId);
        file = entry->file;
    }
    return loadFile(file, shotId);
}

Expected<ShotRecord> ShotStore::loadReconstruction(const std::string& shotId, std::size_t k) const {
    fs::path file;
    {
        std::lock_guard lock(impl_->mutex);
        const storage::ShotEntry* entry = impl_->index.find(shotId);
        if (entry == nullptr) return unknownShot(shotId);
        for (const auto& r : entry->recons) {
            if (r.k == k) file = r.file;
        }
        if (file.empty()) {
            Error e = Error::notFound(
                "reconstruction", "shot " + shotId + " has no reconstruction " + std::to_string(k));
            e.data["shot_id"] = shotId;
            e.data["k"] = static_cast<std::int64_t>(k);
            return e;
        }
    }
    return loadFile(file, shotId);
}

}  // namespace cup::daemon

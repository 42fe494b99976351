#include "picture_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <optional>
#include <utility>

#include "../storage/atomic_file.h"
#include "../util/guarded.h"

namespace cup::daemon::pictures {
namespace {

using Clock = std::chrono::steady_clock;

// A picture's bytes from disk; an empty result if it is not there (or vanished meanwhile).
std::vector<std::uint8_t> readIfPresent(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return {};
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool allOnDisk(const std::filesystem::path& dir, const ShotPictureInput& input) {
    for (PictureItem item : kPictureItems) {
        if (!pictureAvailable(input.shotId, input.summary, item)) continue;
        std::error_code ec;
        if (!std::filesystem::exists(dir / pictureFileName(input.shotId, item), ec)) return false;
    }
    return true;
}

}  // namespace

PictureService::PictureService(std::filesystem::path shotsDir, PictureServiceOptions options)
    : shotsDir_(std::move(shotsDir)), options_(options) {
    worker_ = std::thread([this] { run(); });
}

PictureService::~PictureService() {
    {
        std::lock_guard lock(mutex_);
        stop_ = true;
        stats_.dropped += queue_.size();
        queue_.clear();
    }
    changed_.notify_all();
    if (worker_.joinable()) worker_.join();
}

std::filesystem::path PictureService::pathOf(const std::string& shotId, PictureItem item) const {
    return shotsDir_ / pictureFileName(shotId, item);
}

void PictureService::submit(ShotPictureInput input) {
    {
        std::lock_guard lock(mutex_);
        if (stop_) return;
        if (queue_.size() >= std::max<std::size_t>(options_.maxQueued, 1)) {
            spdlog::warn("pictures: queue full, shot {} left undrawn (drawn when shot.data asks)",
                         queue_.front().shotId);
            queue_.pop_front();
            ++stats_.dropped;
        }
        queue_.push_back(std::move(input));
    }
    changed_.notify_all();
}

void PictureService::run() {
    std::unique_lock lock(mutex_);
    while (true) {
        changed_.wait(lock, [this] { return stop_ || !queue_.empty(); });
        if (stop_) return;
        ShotPictureInput input = std::move(queue_.front());
        queue_.pop_front();
        if (drawing_.count(input.shotId) != 0) {  // shot.data is drawing it already
            changed_.notify_all();
            continue;
        }
        drawing_.insert(input.shotId);
        lock.unlock();
        guarded("pictures", [&] {
            if (!allOnDisk(shotsDir_, input)) {
                (void)drawAll(input, PictureItem::kStreak);  // every picture; failures are logged
                std::lock_guard statsLock(mutex_);
                ++stats_.drawnInBackground;
            }
        });
        lock.lock();
        drawing_.erase(input.shotId);
        changed_.notify_all();
    }
}

Expected<std::vector<std::uint8_t>> PictureService::drawAll(const ShotPictureInput& input,
                                                            PictureItem wanted) {
    const auto started = Clock::now();
    Expected<std::vector<std::uint8_t>> result =
        Error::internal("picture " + std::string(itemName(wanted)) + " was not drawn");
    for (PictureItem item : kPictureItems) {
        if (!pictureAvailable(input.shotId, input.summary, item)) {
            if (item == wanted)
                result = pictureAvailable(input.shotId, input.summary, item).error();
            continue;
        }
        Expected<std::vector<std::uint8_t>> png = Error::internal("no picture");
        try {
            png = renderPicture(input, item);
        } catch (const std::exception& e) {  // OpenCV throws cv::Exception on bad input
            png = Error::internal("drawing the " + std::string(itemName(item)) +
                                  " picture failed: " + e.what());
        }
        if (!png) {
            spdlog::warn("pictures: shot {}: {}", input.shotId, png.error().describe());
        } else if (auto written = storage::writeFileAtomically(pathOf(input.shotId, item), *png,
                                                               options_.sync);
                   !written) {
            // Still served from memory this time; drawn again when asked again.
            spdlog::warn("pictures: shot {}: {}", input.shotId, written.error().describe());
            std::lock_guard lock(mutex_);
            ++stats_.writeFailures;
        }
        if (item == wanted) result = std::move(png);
    }
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
    {
        std::lock_guard lock(mutex_);
        stats_.lastDrawMs = ms;
    }
    spdlog::debug("pictures: shot {} drawn in {:.1f} ms", input.shotId, ms);
    return result;
}

void PictureService::release(const std::string& shotId) {
    {
        std::lock_guard lock(mutex_);
        drawing_.erase(shotId);
    }
    changed_.notify_all();
}

Expected<std::vector<std::uint8_t>> PictureService::get(const std::string& shotId,
                                                        const nlohmann::json& summary,
                                                        PictureItem item, const Loader& load) {
    CUP_TRY(pictureAvailable(shotId, summary, item));
    const std::filesystem::path path = pathOf(shotId, item);
    const auto deadline = Clock::now() + options_.waitLimit;
    std::unique_lock lock(mutex_);
    while (true) {
        if (drawing_.count(shotId) != 0) {
            if (!changed_.wait_until(lock, deadline, [&] { return drawing_.count(shotId) == 0; })) {
                Error e{ErrorCode::kTimeout,
                        "the " + std::string(itemName(item)) + " picture of shot " + shotId +
                            " is still being drawn; ask again",
                        {}};
                e.data["shot_id"] = shotId;
                return e;
            }
            continue;
        }
        // Not being drawn: on disk (whole, it was renamed into place), or ours to draw.
        lock.unlock();
        std::vector<std::uint8_t> bytes = readIfPresent(path);
        lock.lock();
        if (!bytes.empty()) return bytes;
        if (drawing_.count(shotId) != 0) continue;  // claimed while we looked: wait for it
        break;
    }
    drawing_.insert(shotId);
    std::optional<ShotPictureInput> input;
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
        if (it->shotId == shotId) {  // queued: draw it now, from memory
            input = std::move(*it);
            queue_.erase(it);
            break;
        }
    }
    lock.unlock();
    if (!input) {
        auto loaded = load();
        if (!loaded) {
            release(shotId);
            return fail(std::move(loaded).error());
        }
        input = std::move(*loaded);
    }
    auto png = drawAll(*input, item);
    {
        std::lock_guard statsLock(mutex_);
        ++stats_.drawnOnDemand;
    }
    release(shotId);
    return png;
}

bool PictureService::waitIdle(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, timeout, [this] { return queue_.empty() && drawing_.empty(); });
}

PictureStats PictureService::stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
}

}  // namespace cup::daemon::pictures

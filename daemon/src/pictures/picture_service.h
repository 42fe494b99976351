#pragma once
// Draws each saved shot's pictures off the shot's critical path and hands them to shot.data.
//
// After a shot's file is renamed into place the pipeline submit()s what the pictures are drawn
// from (moved, not copied); one background thread draws and writes them beside the file
// (atomically: a *.png that exists is whole). shot.data calls get(): a picture on disk is
// read; one being drawn is waited for; a shot still queued is taken out of the queue and drawn
// at once on the caller's thread; any other shot (drawn before a crash, or dropped from a full
// queue) is loaded from the store and drawn then. Each shot is drawn by one thread at a time,
// so two callers never write the same file, and none reads a half-drawn one.
//
// The queue is bounded (a long sweep on a slow disk must not hold cubes without end): when it
// is full the oldest shot leaves it, to be drawn on demand if anyone asks.
// Thread-safe. The destructor stops the thread after the drawing in hand; queued shots are
// dropped (drawn on demand after a restart).

#include <cup/core/expected.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "shot_pictures.h"

namespace cup::daemon::pictures {

struct PictureServiceOptions {
    bool sync = true;                            // fsync each PNG before it is renamed
    std::size_t maxQueued = 4;                   // shots waiting to be drawn
    std::chrono::milliseconds waitLimit{60000};  // longest get() waits for another drawer
};

struct PictureStats {
    std::size_t drawnInBackground = 0;
    std::size_t drawnOnDemand = 0;
    std::size_t dropped = 0;  // left the full queue undrawn
    std::size_t writeFailures = 0;
    double lastDrawMs = 0;  // all pictures of the last shot drawn: render + encode + write
};

class PictureService {
public:
    explicit PictureService(std::filesystem::path shotsDir, PictureServiceOptions options = {});
    ~PictureService();
    PictureService(const PictureService&) = delete;
    PictureService& operator=(const PictureService&) = delete;

    // Queues a saved shot's pictures; returns at once.
    void submit(ShotPictureInput input);

    using Loader = std::function<Expected<ShotPictureInput>()>;
    // The PNG bytes of one picture of a stored shot whose summary is `summary`. not_found for a
    // picture the shot does not have (pictureAvailable); timeout if another thread's drawing
    // takes longer than waitLimit; the loader's error if the shot cannot be read.
    Expected<std::vector<std::uint8_t>> get(const std::string& shotId,
                                            const nlohmann::json& summary, PictureItem item,
                                            const Loader& load);

    // True once nothing is queued or being drawn (bounded by timeout).
    bool waitIdle(std::chrono::milliseconds timeout);
    PictureStats stats() const;
    std::filesystem::path pathOf(const std::string& shotId, PictureItem item) const;

private:
    void run();
    // Draws and writes every picture the shot has; the bytes of `wanted` come back (an
    // error if it cannot be drawn). Called without the lock, by the thread that claimed it.
    Expected<std::vector<std::uint8_t>> drawAll(const ShotPictureInput& input, PictureItem wanted);
    void release(const std::string& shotId);

    const std::filesystem::path shotsDir_;
    const PictureServiceOptions options_;
    mutable std::mutex mutex_;
    std::condition_variable changed_;
    std::deque<ShotPictureInput> queue_;
    std::set<std::string> drawing_;  // shots claimed by a thread now
    bool stop_ = false;
    PictureStats stats_;
    std::thread worker_;
};

}  // namespace cup::daemon::pictures

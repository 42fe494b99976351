#pragma once
// One cupd per data dir: an exclusive flock on DATA_DIR/.cupd.lock, held for the daemon's life,
// with the holder's pid written in it so that a second daemon can say whom it met. The kernel
// drops the lock when the process ends however it ends, so a crash leaves nothing to clean up;
// the file itself stays (removing it would race with a daemon that is just opening it).
// Move-only; not shared between threads.

#include <filesystem>

#include <cup/core/expected.h>

namespace cup::daemon::storage {

class DataDirLock {
public:
    // Creates the data dir if needed. Held by another process: kBusy naming the data dir and
    // that process's pid (data {data_dir, lock_file, pid}).
    static Expected<DataDirLock> acquire(const std::filesystem::path& dataDir);

    DataDirLock(DataDirLock&& other) noexcept;
    DataDirLock& operator=(DataDirLock&& other) noexcept;
    DataDirLock(const DataDirLock&) = delete;
    DataDirLock& operator=(const DataDirLock&) = delete;
    ~DataDirLock();

    const std::filesystem::path& file() const { return file_; }

private:
    DataDirLock(int fd, std::filesystem::path file) : fd_(fd), file_(std::move(file)) {}

    int fd_ = -1;
    std::filesystem::path file_;
};

}  // namespace cup::daemon::storage

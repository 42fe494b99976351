#include "data_dir_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

namespace cup::daemon::storage {

namespace fs = std::filesystem;

namespace {

Error fileError(const fs::path& file, const std::string& what) {
    Error e = Error::internal("cannot lock the data dir: " + what + " " + file.string() + ": " +
                              std::strerror(errno));
    e.data["path"] = file.string();
    return e;
}

// The pid the holder wrote, or an empty string while it has not written it yet.
std::string readPid(int fd) {
    char text[32] = {};
    const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
    std::string pid(text, n > 0 ? static_cast<std::size_t>(n) : 0);
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    return pid;
}

}  // namespace

Expected<DataDirLock> DataDirLock::acquire(const fs::path& dataDir) {
    const fs::path dir = fs::absolute(dataDir).lexically_normal();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
        Error e = Error::internal("cannot create the data dir " + dir.string() + ": " +
                                  ec.message());
        e.data["path"] = dir.string();
        return e;
    }
    const fs::path file = dir / ".cupd.lock";
    // CLOEXEC: a child process must not inherit (and so prolong) the lock.
    const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return fileError(file, "cannot open");
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        if (errno != EWOULDBLOCK) {
            Error e = fileError(file, "cannot lock");
            ::close(fd);
            return e;
        }
        const std::string pid = readPid(fd);
        ::close(fd);
        Error e{ErrorCode::kBusy,
                "the data dir " + dir.string() + " is in use by another cupd (pid " +
                    (pid.empty() ? std::string("unknown") : pid) + ", holding " + file.string() +
                    "); stop that one, or give this one another --data-dir",
                {}};
        e.data["data_dir"] = dir.string();
        e.data["lock_file"] = file.string();
        e.data["pid"] = pid;
        return e;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) != 0 ||
        ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
        Error e = fileError(file, "cannot write the pid to");
        ::close(fd);
        return e;
    }
    return DataDirLock(fd, file);
}

DataDirLock::DataDirLock(DataDirLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), file_(std::move(other.file_)) {}

DataDirLock& DataDirLock::operator=(DataDirLock&& other) noexcept {
    if (this != &other) {
        if (fd_ >= 0) ::close(fd_);
        fd_ = std::exchange(other.fd_, -1);
        file_ = std::move(other.file_);
    }
    return *this;
}

DataDirLock::~DataDirLock() {
    if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace cup::daemon::storage

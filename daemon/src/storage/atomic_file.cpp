#include "atomic_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include <fcntl.h>
#include <unistd.h>

namespace cup::daemon::storage {
namespace {

Error ioError(const std::string& doing, const std::filesystem::path& path, int errnum) {
    const std::string cause = std::strerror(errnum);
    Error e = Error::internal("cannot save " + path.string() + ": " + doing + " failed: " + cause);
    e.data["path"] = path.string();
    e.data["cause"] = cause;
    e.data["errno"] = static_cast<std::int64_t>(errnum);
    return e;
}

class Fd {
public:
    explicit Fd(int fd) : fd_(fd) {}
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() {
        if (fd_ >= 0) ::close(fd_);
    }
    int get() const { return fd_; }
    // close() reports deferred write errors (NFS, quota), so its result matters.
    int close() {
        const int rc = ::close(fd_);
        fd_ = -1;
        return rc;
    }

private:
    int fd_;
};

// False with errno set on failure.
bool writeAll(int fd, std::span<const std::uint8_t> bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            return false;
        }
        done += static_cast<std::size_t>(n);
    }
    return true;
}

// The rename is only durable once the folder is synced too; failing that is not worth failing
// a shot whose data is already safe in the file, so it is best effort.
void syncFolder(const std::filesystem::path& folder) {
    const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return;
    (void)::fsync(fd);
    ::close(fd);
}

}  // namespace

std::filesystem::path temporaryPath(const std::filesystem::path& target) {
    std::filesystem::path tmp = target;
    tmp += ".tmp";
    return tmp;
}

Status writeFileAtomically(const std::filesystem::path& target, std::span<const std::uint8_t> bytes,
                           bool sync) {
    const std::filesystem::path tmp = temporaryPath(target);
    Fd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (fd.get() < 0) {
        const int errnum = errno;
        return ioError("creating " + tmp.filename().string(), target, errnum);
    }

    const std::string tmpName = tmp.filename().string();
    // Takes errno first, before anything can overwrite it.
    auto abandon = [&](const char* doing) {
        const int errnum = errno;
        if (fd.get() >= 0) fd.close();
        ::unlink(tmp.c_str());
        return ioError(std::string(doing) + " " + tmpName, target, errnum);
    };
    if (!writeAll(fd.get(), bytes)) return abandon("writing");
    if (sync && ::fsync(fd.get()) != 0) return abandon("syncing");
    if (fd.close() != 0) return abandon("closing");
    if (::rename(tmp.c_str(), target.c_str()) != 0) return abandon("renaming");
    if (sync) syncFolder(target.parent_path());
    return ok();
}

}  // namespace cup::daemon::storage

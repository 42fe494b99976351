#include "unix_listener.h"

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace cup::daemon::net {

namespace {

namespace fs = std::filesystem;

Error pathError(const std::string& path, const std::string& expected, const std::string& why) {
    return Error::invalidParams("unix_socket", expected, path,
                                "cannot use the Unix socket path '" + path + "': " + why);
}

const char* kindOf(mode_t mode) {
    if (S_ISREG(mode)) return "a regular file";
    if (S_ISDIR(mode)) return "a folder";
    if (S_ISLNK(mode)) return "a symbolic link";
    if (S_ISFIFO(mode)) return "a named pipe";
    return "not a socket";
}

// True when a process accepts connections on the socket at `path`.
bool someoneListens(const std::string& path) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) return false;
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::strncpy(address.sun_path, path.c_str(), sizeof address.sun_path - 1);
    const int r = ::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address);
    // EAGAIN: its backlog is full, which is someone listening too.
    const bool listening = r == 0 || errno == EAGAIN;
    ::close(fd);
    return listening;
}

// What is at `path` now: nothing or a stale socket is fine; anything else is the error.
Status checkExisting(const std::string& path) {
    struct stat info {};
    if (::lstat(path.c_str(), &info) != 0) {
        if (errno == ENOENT) return ok();
        return pathError(path, "a path cupd can create", std::strerror(errno));
    }
    if (!S_ISSOCK(info.st_mode)) {
        return pathError(path, "a free path or a stale socket",
                         std::string(kindOf(info.st_mode)) +
                             " is there, not a socket, and cupd does not delete it; remove it "
                             "yourself or choose another unix_socket / --unix");
    }
    if (someoneListens(path)) {
        return pathError(path, "a free path or a stale socket",
                         "a process is listening on it (another cupd?); stop it or choose "
                         "another unix_socket / --unix");
    }
    return ok();
}

}  // namespace

Expected<UnixSocketFile> bindUnixListener(asio::local::stream_protocol::acceptor& acceptor,
                                          const std::string& path) {
    CUP_TRY(checkExisting(path));
    const fs::path target = fs::absolute(path);
    std::string pattern = (target.parent_path() / ".cupd-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
        return pathError(path, "a path in a folder cupd can write",
                         "cannot make a folder beside it: " + std::string(std::strerror(errno)));
    }
    const fs::path folder = pattern;  // 0700: nobody else can reach the socket inside
    const fs::path inside = folder / "s";
    std::error_code ignored;
    auto fail = [&](const std::string& why) {
        asio::error_code closeIgnored;
        acceptor.close(closeIgnored);
        fs::remove(inside, ignored);
        fs::remove(folder, ignored);
        return pathError(path, "a path cupd can bind a socket at", why);
    };
    if (inside.native().size() >= sizeof(sockaddr_un{}.sun_path)) {
        return fail("the path is too long for a Unix socket (the temporary name " +
                    inside.string() + " has to fit " +
                    std::to_string(sizeof(sockaddr_un{}.sun_path) - 1) + " bytes too)");
    }
    asio::error_code ec;
    const asio::local::stream_protocol::endpoint endpoint(inside.string());
    if (acceptor.open(endpoint.protocol(), ec); ec) return fail(ec.message());
    if (acceptor.bind(endpoint, ec); ec) return fail(ec.message());
    if (::chmod(inside.c_str(), S_IRUSR | S_IWUSR) != 0) return fail(std::strerror(errno));
    if (acceptor.listen(asio::socket_base::max_listen_connections, ec); ec) {
        return fail(ec.message());
    }
    struct stat info {};
    if (::lstat(inside.c_str(), &info) != 0) return fail(std::strerror(errno));
    // Replaces a stale socket (checked above) in one step: the path is never missing meanwhile.
    if (::rename(inside.c_str(), target.c_str()) != 0) return fail(std::strerror(errno));
    fs::remove(folder, ignored);
    return UnixSocketFile{target.string(), info.st_dev, info.st_ino};
}

void removeUnixSocket(const UnixSocketFile& file) {
    struct stat info {};
    if (::lstat(file.path.c_str(), &info) != 0) return;
    if (info.st_dev == file.device && info.st_ino == file.inode) ::unlink(file.path.c_str());
}

}  // namespace cup::daemon::net

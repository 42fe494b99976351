#pragma once
// The Unix socket's file. Whoever can open it gets the role access.unix_role, so it must never
// exist with wider permissions than 0600: it is bound inside a fresh 0700 folder beside the
// target, made 0600 there, and only then renamed into place. What is at the path already
// decides: nothing, or a socket nobody listens on (left by a crash), is replaced; a socket
// someone listens on, or anything that is not a socket, is an error naming the path — cupd
// never deletes a file it did not make. Thread-safe (no shared state).

#include <sys/types.h>

#include <string>

#include <asio/local/stream_protocol.hpp>

#include <cup/core/expected.h>

namespace cup::daemon::net {

// The socket file as bound, so that stop removes it only while it is still this one.
struct UnixSocketFile {
    std::string path;
    dev_t device = 0;
    ino_t inode = 0;
};

// Opens, binds and listens `acceptor` at `path`. Errors are invalid_params naming `path`
// (field "unix_socket").
Expected<UnixSocketFile> bindUnixListener(asio::local::stream_protocol::acceptor& acceptor,
                                          const std::string& path);
// Removes the file if it is still the socket that was bound (not one a later daemon put there).
void removeUnixSocket(const UnixSocketFile& file);

}  // namespace cup::daemon::net

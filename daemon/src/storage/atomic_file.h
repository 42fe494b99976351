#pragma once
// A file that appears whole or not at all: written to `<target>.tmp`, synced, renamed. Plain
// POSIX calls, so that a full disk or a read-only folder comes back with errno's own words.
// Thread-safe (no shared state); two writers of the same target are the caller's to prevent.

#include <cstdint>
#include <filesystem>
#include <span>

#include <cup/core/expected.h>

namespace cup::daemon::storage {

std::filesystem::path temporaryPath(const std::filesystem::path& target);  // "<target>.tmp"

// On failure the temporary file is removed and `target` is untouched; the error (internal)
// names the file and the cause, with data {path, cause, errno}.
Status writeFileAtomically(const std::filesystem::path& target, std::span<const std::uint8_t> bytes,
                           bool sync);

}  // namespace cup::daemon::storage

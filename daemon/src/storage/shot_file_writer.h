#pragma once
// Builds a shot's HDF5 file (the layout of shot_store.h) as bytes in memory. The chunks are
// encoded first, on several threads and without the HDF5 lock; the lock is then held only while
// the library assembles the file in memory (HDF5's core driver, a few ms), never during disk I/O.
// Thread-safe.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <cup/core/expected.h>
#include <cup/daemon/shot_store.h>

#include "byte_buffer.h"

namespace cup::daemon::storage {

struct ReconOf {
    std::string shotId;
    std::size_t k = 0;
};

// `record.summary` is written as it is (the store has set shot_id, time and file). `target`
// only names the file in error messages. Arrays whose sizes disagree with their shapes are an
// internal error.
Expected<Bytes> shotFileImage(const ShotRecord& record, const std::optional<ReconOf>& recon,
                              const std::filesystem::path& target);

}  // namespace cup::daemon::storage

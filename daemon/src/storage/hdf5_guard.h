#pragma once
// The one lock around every HDF5 call in the process, and HDF5's error text for our messages.
// Debian's libhdf5 is the serial build: its global state (ids, caches, error stack) is not
// thread-safe, so any thread that touches HDF5 — ShotStore or anyone else — holds this lock for
// as long as it holds HDF5 objects (their destructors are HDF5 calls too).

#include <mutex>
#include <string>

namespace cup::daemon::storage {

class Hdf5Lock {
public:
    Hdf5Lock();  // blocks until this thread may use HDF5
    Hdf5Lock(const Hdf5Lock&) = delete;
    Hdf5Lock& operator=(const Hdf5Lock&) = delete;

    // What the library said about its most recent failure, innermost cause first
    // ("file signature not found; unable to open file"), or empty. Clears it.
    std::string takeError();

private:
    std::unique_lock<std::mutex> lock_;
};

}  // namespace cup::daemon::storage

#include "hdf5_guard.h"

#include <cstddef>
#include <vector>

#include <H5Cpp.h>

namespace cup::daemon::storage {
namespace {

std::mutex& hdf5Mutex() {
    static std::mutex mutex;
    return mutex;
}

// Guarded by hdf5Mutex(): only a thread holding it makes the HDF5 calls that fill it.
std::string& lastError() {
    static std::string text;
    return text;
}

herr_t collectDescription(unsigned position, const H5E_error2_t* entry, void* data) {
    auto* descriptions = static_cast<std::vector<std::string>*>(data);
    if (position < 3 && entry->desc != nullptr && entry->desc[0] != '\0') {
        descriptions->emplace_back(entry->desc);
    }
    return 0;
}

// Installed as HDF5's automatic error handler: called when an API call fails, while the error
// stack still holds the cause. By the time a C++ exception reaches a catch, destructors of other
// HDF5 objects have made new API calls and cleared that stack.
herr_t captureError(hid_t stack, void*) {
    std::vector<std::string> descriptions;
    H5Ewalk2(stack, H5E_WALK_UPWARD, collectDescription, &descriptions);
    std::string text;
    for (const auto& d : descriptions) {
        if (!text.empty()) text += "; ";
        text += d;
    }
    // Keep the first failure of a sequence: later ones (closing what failed) only echo it.
    if (lastError().empty()) lastError() = text;
    return 0;
}

// Set at every lock rather than once: other code in the process (H5::Exception::dontPrint())
// may have replaced it. Also stops the library printing error stacks on stderr, which a damaged
// file in the data dir would otherwise do at every start.
void installErrorHandler() { H5Eset_auto2(H5E_DEFAULT, captureError, nullptr); }

}  // namespace

Hdf5Lock::Hdf5Lock() : lock_(hdf5Mutex()) {
    installErrorHandler();
    lastError().clear();
}

std::string Hdf5Lock::takeError() {
    std::string text = std::move(lastError());
    lastError().clear();
    return text;
}

}  // namespace cup::daemon::storage

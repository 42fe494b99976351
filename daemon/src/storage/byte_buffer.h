#pragma once
// A byte vector whose growth does not zero the new bytes. Shot files are megabytes that are
// always written before they are read; zeroing them first doubles the memory traffic of a save
// and takes the page faults in a separate pass. Not thread-safe (a plain vector).

#include <cstdint>
#include <memory>
#include <vector>

namespace cup::daemon::storage {

template <typename T>
struct DefaultInitAllocator : std::allocator<T> {
    template <typename U>
    struct rebind {
        using other = DefaultInitAllocator<U>;
    };
    DefaultInitAllocator() = default;
    template <typename U>
    DefaultInitAllocator(const DefaultInitAllocator<U>&) noexcept {}  // NOLINT: rebinding

    template <typename U>
    void construct(U* p) noexcept {
        ::new (static_cast<void*>(p)) U;  // default-initialise: no zeroing
    }
    template <typename U, typename... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
};

using Bytes = std::vector<std::uint8_t, DefaultInitAllocator<std::uint8_t>>;

}  // namespace cup::daemon::storage

#pragma once
// Every thread of cupd runs its loop body through guarded(): an exception that escapes a thread
// entry calls std::terminate and ends the daemon with every client's work. Here it is logged
// with the component's name and that one round is lost; the thread goes on.

#include <exception>
#include <utility>

#include <spdlog/spdlog.h>

namespace cup::daemon {

// Runs `body`; true when it returned, false when it threw (logged under `component`).
template <typename Body>
bool guarded(const char* component, Body&& body) noexcept {
    try {
        std::forward<Body>(body)();
        return true;
    } catch (const std::exception& e) {
        try {
            spdlog::error("{}: {}; the daemon goes on", component, e.what());
        } catch (...) {
        }
    } catch (...) {
        try {
            spdlog::error("{}: a non-standard exception; the daemon goes on", component);
        } catch (...) {
        }
    }
    return false;
}

}  // namespace cup::daemon

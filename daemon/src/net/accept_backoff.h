#pragma once
// What a listener does when accept() fails for want of resources (EMFILE, ENFILE, ENOBUFS,
// ENOMEM, or any failure that is not the client's): the connection stays in the kernel's
// backlog and the listener stays readable, so retrying at once would spin on it. It waits
// instead — 100 ms, doubling up to 1 s — and says so once per episode; a connection that closes
// (freeing a descriptor) ends the wait early.
// Thread-bound: the io thread.

#include <chrono>
#include <functional>
#include <string>

#include <asio/error_code.hpp>
#include <asio/io_context.hpp>
#include <asio/steady_timer.hpp>

namespace cup::daemon::net {

class AcceptBackoff {
public:
    AcceptBackoff(asio::io_context& io, std::string listener);

    // Runs `retry` after the current pause (logging the first of an episode).
    void pause(const asio::error_code& ec, std::function<void()> retry);
    // An accept succeeded: ends an episode (saying so) and resets the pause.
    void accepted();
    // A descriptor was freed: a paused listener retries now.
    void wake();
    // The listener closes: a pending retry is dropped.
    void cancel();
    bool paused() const { return waiting_; }

private:
    static constexpr std::chrono::milliseconds kFirstPause{100};
    static constexpr std::chrono::milliseconds kLongestPause{1000};

    asio::steady_timer timer_;
    std::string listener_;
    std::chrono::milliseconds nextPause_ = kFirstPause;
    bool inEpisode_ = false;
    bool waiting_ = false;
    bool cancelled_ = false;
};

}  // namespace cup::daemon::net

#include "accept_backoff.h"

#include <algorithm>

#include <spdlog/spdlog.h>

namespace cup::daemon::net {

AcceptBackoff::AcceptBackoff(asio::io_context& io, std::string listener)
    : timer_(io), listener_(std::move(listener)) {}

void AcceptBackoff::pause(const asio::error_code& ec, std::function<void()> retry) {
    if (!inEpisode_) {
        // Once: a daemon out of descriptors would otherwise write a line per retry.
        spdlog::warn("{}: cannot accept connections: {}; pausing, and retrying every {} ms at "
                     "most or when a connection closes",
                     listener_, ec.message(), kLongestPause.count());
        inEpisode_ = true;
    }
    waiting_ = true;
    timer_.expires_after(nextPause_);
    nextPause_ = std::min(nextPause_ * 2, kLongestPause);
    timer_.async_wait([this, retry = std::move(retry)](const asio::error_code&) {
        // Woken early or on time alike; only a closing listener drops the retry.
        waiting_ = false;
        if (!cancelled_) retry();
    });
}

void AcceptBackoff::accepted() {
    if (inEpisode_) spdlog::info("{}: accepting connections again", listener_);
    inEpisode_ = false;
    nextPause_ = kFirstPause;
}

void AcceptBackoff::wake() {
    if (waiting_) timer_.cancel();
}

void AcceptBackoff::cancel() {
    cancelled_ = true;
    timer_.cancel();
}

}  // namespace cup::daemon::net

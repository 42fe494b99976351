#pragma once
// What `cupctl shot` shows on stderr while cupd works on the shot, from its shot.progress
// events: on a terminal a progress bar redrawn in place, otherwise (a log, CI) one line per
// stage so that the output stays readable. Thread-bound.

#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

namespace cup::cupctl {

class ShotProgress {
public:
    ShotProgress(std::ostream& out, bool terminal) : out_(out), terminal_(terminal) {}
    // An `event` notification as RpcClient hands it over; other topics are ignored.
    void onEvent(const nlohmann::json& event);
    // Clears the bar, so that what follows starts on a clean line.
    void finish();

private:
    void drawBar(const nlohmann::json& data);

    std::ostream& out_;
    bool terminal_;
    std::string stage_;
    bool barShown_ = false;
};

}  // namespace cup::cupctl

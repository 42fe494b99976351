#pragma once
// What the simulated streak unit answers to one RemoteEx command line, and the settings it
// keeps. Pure: no sockets, no clock. Not thread-safe (the server holds its lock around it).

#include <string>
#include <string_view>

#include <cup/sim/protocol/remoteex_manual.h>
#include <cup/sim/streak_unit_server.h>

namespace cup::sim {

// One reply: code, the command's name, values.
struct StreakUnitReply {
    int code = remoteex::kSuccess;
    std::string name;
    std::vector<std::string> values;
};

class StreakUnitModel {
public:
    explicit StreakUnitModel(const StreakUnitServerConfig& config);

    StreakUnitReply handle(std::string_view line);

    const StreakSettings& settings() const { return settings_; }
    bool applicationStarted() const { return appStarted_; }

private:
    using Reply = StreakUnitReply;
    Reply deviceCommand(const remoteex::Request& command);
    Reply get(const std::string& name, std::string_view parameter);
    Reply set(const std::string& name, std::string_view parameter, const std::string& value);
    Reply info(const std::string& name, std::string_view parameter);
    std::string timeRangeSpelling() const;

    std::vector<std::string> timeRanges_;
    int mcpGainMin_;
    int mcpGainMax_;
    bool requireAppStart_;
    bool appStarted_ = false;
    StreakSettings settings_;
};

}  // namespace cup::sim

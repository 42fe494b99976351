#include "streak_unit_model.h"

#include <charconv>
#include <optional>
#include <cmath>

namespace cup::sim {

namespace {

namespace rx = remoteex;

bool nameCharacter(char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

// The name to answer a malformed line with: what precedes '(' if it is a name at all.
std::string nameOf(std::string_view line) {
    const std::string_view head = line.substr(0, line.find('('));
    if (head.empty()) return "Unknown";
    for (char c : head) {
        if (!nameCharacter(c)) return "Unknown";
    }
    return std::string(head);
}

std::optional<int> integer(const std::string& text) {
    int value = 0;
    const char* end = text.data() + text.size();
    const auto parsed = std::from_chars(text.data(), end, value);
    if (parsed.ec != std::errc() || parsed.ptr != end) return std::nullopt;
    return value;
}

}  // namespace

StreakUnitModel::StreakUnitModel(const StreakUnitServerConfig& config)
    : timeRanges_(config.timeRanges),
      mcpGainMin_(config.mcpGainMin),
      mcpGainMax_(config.mcpGainMax),
      requireAppStart_(config.requireAppStart),
      settings_(config.initial) {}

std::string StreakUnitModel::timeRangeSpelling() const {
    for (const std::string& spelling : timeRanges_) {
        const auto seconds = rx::secondsOfTimeRange(spelling);
        if (seconds && std::fabs(*seconds - settings_.timeRange) <= 1e-6 * settings_.timeRange) {
            return spelling;
        }
    }
    return rx::spellTimeRange(settings_.timeRange);
}

StreakUnitReply StreakUnitModel::handle(std::string_view line) {
    auto command = rx::parseRequest(line);
    if (!command) return Reply{rx::kSyntax, nameOf(line), {}};
    const std::string& name = command->name;
    if (rx::sameWord(name, rx::kAppStart)) {
        appStarted_ = true;
        return Reply{rx::kSuccess, std::string(rx::kAppStart), {}};
    }
    if (rx::sameWord(name, rx::kAppEnd)) {
        appStarted_ = false;
        return Reply{rx::kSuccess, std::string(rx::kAppEnd), {}};
    }
    if (rx::sameWord(name, rx::kStop)) return Reply{rx::kSuccess, std::string(rx::kStop), {}};
    if (rx::sameWord(name, rx::kDevParamGet) || rx::sameWord(name, rx::kDevParamSet) ||
        rx::sameWord(name, rx::kDevParamInfoEx)) {
        return deviceCommand(*command);
    }
    return Reply{rx::kUnknownName, name, {}};
}

StreakUnitReply StreakUnitModel::deviceCommand(const rx::Request& command) {
    const bool isSet = rx::sameWord(command.name, rx::kDevParamSet);
    const bool isGet = rx::sameWord(command.name, rx::kDevParamGet);
    const std::string name(isSet   ? rx::kDevParamSet
                           : isGet ? rx::kDevParamGet
                                   : rx::kDevParamInfoEx);
    if (requireAppStart_ && !appStarted_) return Reply{rx::kNotPossibleNow, name, {}};
    const std::size_t needed = isSet ? 3 : 2;
    if (command.arguments.size() < needed) return Reply{rx::kMissingParameter, name, {}};
    if (command.arguments.size() > needed) return Reply{rx::kSyntax, name, {}};
    if (!rx::sameWord(command.arguments[0], rx::kStreakcamera)) {
        return Reply{rx::kUnknownName, name, {}};
    }
    const std::string& parameter = command.arguments[1];
    if (isSet) return set(name, parameter, command.arguments[2]);
    if (isGet) return get(name, parameter);
    return info(name, parameter);
}

StreakUnitReply StreakUnitModel::get(const std::string& name, std::string_view parameter) {
    if (parameter == rx::kTimeRange) return Reply{rx::kSuccess, name, {timeRangeSpelling()}};
    if (parameter == rx::kMcpGain) {
        return Reply{rx::kSuccess, name, {std::to_string(settings_.mcpGain)}};
    }
    if (parameter == rx::kMode) {
        const auto mode = settings_.mode == StreakMode::kFocus ? rx::kFocus : rx::kOperate;
        return Reply{rx::kSuccess, name, {std::string(mode)}};
    }
    if (parameter == rx::kShutter) {
        return Reply{rx::kSuccess, name,
                     {std::string(settings_.shutterOpen ? rx::kOpen : rx::kClosed)}};
    }
    return Reply{rx::kUnknownName, name, {}};
}

StreakUnitReply StreakUnitModel::set(const std::string& name, std::string_view parameter,
                               const std::string& value) {
    if (parameter == rx::kTimeRange) {
        const auto wanted = rx::secondsOfTimeRange(value);
        if (!wanted) return Reply{rx::kOutOfRange, name, {}};
        for (const std::string& spelling : timeRanges_) {
            const auto choice = rx::secondsOfTimeRange(spelling);
            if (choice && std::fabs(*choice - *wanted) <= 1e-6 * *choice) {
                settings_.timeRange = *choice;
                return Reply{rx::kSuccess, name, {}};
            }
        }
        return Reply{rx::kOutOfRange, name, {}};
    }
    if (parameter == rx::kMcpGain) {
        const auto gain = integer(value);
        if (!gain || *gain < mcpGainMin_ || *gain > mcpGainMax_) {
            return Reply{rx::kOutOfRange, name, {}};
        }
        settings_.mcpGain = *gain;
        return Reply{rx::kSuccess, name, {}};
    }
    if (parameter == rx::kMode) {
        if (value == rx::kFocus) {
            settings_.mode = StreakMode::kFocus;
        } else if (value == rx::kOperate) {
            settings_.mode = StreakMode::kOperate;
        } else {
            return Reply{rx::kOutOfRange, name, {}};
        }
        return Reply{rx::kSuccess, name, {}};
    }
    if (parameter == rx::kShutter) {
        if (value != rx::kOpen && value != rx::kClosed) return Reply{rx::kOutOfRange, name, {}};
        settings_.shutterOpen = value == rx::kOpen;
        return Reply{rx::kSuccess, name, {}};
    }
    return Reply{rx::kUnknownName, name, {}};
}

StreakUnitReply StreakUnitModel::info(const std::string& name, std::string_view parameter) {
    // Label, current value, type, two flags (enabled, visible), then the details.
    auto head = [&](std::string current, int type) {
        return std::vector<std::string>{std::string(parameter), std::move(current),
                                        std::to_string(type), "1", "1"};
    };
    auto list = [&](std::string current, const std::vector<std::string>& entries) {
        auto values = head(std::move(current), rx::kTypeList);
        values.push_back(std::to_string(entries.size()));
        values.insert(values.end(), entries.begin(), entries.end());
        return Reply{rx::kSuccess, name, values};
    };
    if (parameter == rx::kTimeRange) return list(timeRangeSpelling(), timeRanges_);
    if (parameter == rx::kMode) {
        return list(get(name, parameter).values.front(),
                    {std::string(rx::kFocus), std::string(rx::kOperate)});
    }
    if (parameter == rx::kShutter) {
        return list(get(name, parameter).values.front(),
                    {std::string(rx::kClosed), std::string(rx::kOpen)});
    }
    if (parameter == rx::kMcpGain) {
        auto values = head(std::to_string(settings_.mcpGain), rx::kTypeNumber);
        values.push_back(std::to_string(mcpGainMin_));
        values.push_back(std::to_string(mcpGainMax_));
        values.push_back("1");
        return Reply{rx::kSuccess, name, values};
    }
    return Reply{rx::kUnknownName, name, {}};
}

}  // namespace cup::sim

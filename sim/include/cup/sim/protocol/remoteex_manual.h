#pragma once
// The simulated streak unit's own transcription of Hamamatsu's RemoteEx, HPD-TA's TCP text
// protocol (DEVICES.md "Streak unit"; the open-source Odemis driver hamamatsurx is a working
// client), written apart from the driver's so that the streak tests (tests/drivers/streak_*,
// remoteex_*) check the driver's bytes against it. tests/sim/protocol_manual_test.cpp holds
// these words and codes against DEVICES.md's.
//
// On connect the unit greets "RemoteEx Ready\r" (its data port, command port + 1,
// "RemoteEx Data Ready\r"). A command is "Name(arg,...)\r"; its reply "code,Name,values...\r".
// Value types and pure functions: thread-safe.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cup::sim::remoteex {

inline constexpr char kLineEnd = '\r';
inline constexpr std::string_view kCommandGreeting = "RemoteEx Ready";
inline constexpr std::string_view kDataGreeting = "RemoteEx Data Ready";
inline constexpr std::size_t kLongestCommand = 511;  // longer lines are a syntax error

// The reply's first field (DEVICES.md).
enum Code : int {
    kSuccess = 0,
    kSyntax = 1,
    kUnknownName = 2,
    kNotPossibleNow = 3,
    kAsynchronous = 4,        // messages that answer no command
    kAsynchronousStatus = 5,  // likewise
    kMissingParameter = 6,
    kCannotExecute = 7,
    kFailedDuringExecution = 8,
    kCannotSendData = 9,
    kOutOfRange = 10,
};

// The command words the unit answers.
inline constexpr std::string_view kAppStart = "AppStart";
inline constexpr std::string_view kAppEnd = "AppEnd";
inline constexpr std::string_view kStop = "Stop";
inline constexpr std::string_view kDevParamGet = "DevParamGet";
inline constexpr std::string_view kDevParamSet = "DevParamSet";
inline constexpr std::string_view kDevParamInfoEx = "DevParamInfoEx";

// DevParam…'s device location and the streak camera's parameters, with their values.
inline constexpr std::string_view kStreakcamera = "Streakcamera";
inline constexpr std::string_view kTimeRange = "Time Range";
inline constexpr std::string_view kMcpGain = "MCP Gain";
inline constexpr std::string_view kMode = "Mode";
inline constexpr std::string_view kShutter = "Shutter";
inline constexpr std::string_view kFocus = "Focus";
inline constexpr std::string_view kOperate = "Operate";
inline constexpr std::string_view kOpen = "Open";
inline constexpr std::string_view kClosed = "Closed";

// DevParamInfoEx's reply values: label, current value, type, two flags (enabled, visible);
// then a list (type 2) gives its entry count and the entries, a number (type 1) minimum,
// maximum and step.
inline constexpr int kTypeNumber = 1;
inline constexpr int kTypeList = 2;

// A command line as the unit reads it.
struct Request {
    std::string name;
    std::vector<std::string> arguments;
};
// The line without its '\r'; nullopt when it is not Name(args) (answered with code 1).
std::optional<Request> parseRequest(std::string_view line);
std::string replyLine(int code, std::string_view name, const std::vector<std::string>& values);
// RemoteEx names ignore case.
bool sameWord(std::string_view a, std::string_view b);

// Cuts a byte stream into lines at '\r'; a '\n' after it is dropped.
class LineReader {
public:
    void add(std::string_view bytes) { buffer_.append(bytes); }
    std::optional<std::string> line();

private:
    std::string buffer_;
};

// Time ranges as HPD-TA spells them ("500 ps", "1 ns", "10 us", "1 ms"; also µs and s).
std::optional<double> secondsOfTimeRange(std::string_view text);
std::string spellTimeRange(double seconds);

}  // namespace cup::sim::remoteex

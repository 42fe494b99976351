// The simulated streak unit's RemoteEx (cup/sim/protocol/remoteex_manual.h).

#include <cup/sim/protocol/remoteex_manual.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace cup::sim::remoteex {
namespace {

bool isWordCharacter(char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

struct TimeUnit {
    std::string_view spelling;
    double seconds;
};
// Largest first: a range is spelt in the largest unit that keeps its number ≥ 1.
constexpr TimeUnit kTimeUnits[] = {
    {"s", 1.0}, {"ms", 1e-3}, {"us", 1e-6}, {"ns", 1e-9}, {"ps", 1e-12}};

}  // namespace

std::optional<Request> parseRequest(std::string_view line) {
    if (line.size() > kLongestCommand) return std::nullopt;
    const std::size_t open = line.find('(');
    if (open == std::string_view::npos || open == 0 || line.back() != ')') return std::nullopt;
    Request request;
    request.name = std::string(line.substr(0, open));
    for (const char c : request.name) {
        if (!isWordCharacter(c)) return std::nullopt;
    }
    std::string_view inside = line.substr(open + 1, line.size() - open - 2);
    if (inside.find('(') != std::string_view::npos || inside.find(')') != std::string_view::npos) {
        return std::nullopt;
    }
    while (!inside.empty()) {
        const std::size_t comma = inside.find(',');
        request.arguments.emplace_back(inside.substr(0, comma));
        if (comma == std::string_view::npos) break;
        inside.remove_prefix(comma + 1);
        if (inside.empty()) request.arguments.emplace_back();  // "a," ends with an empty one
    }
    return request;
}

std::string replyLine(int code, std::string_view name, const std::vector<std::string>& values) {
    std::string line = std::to_string(code);
    line += ',';
    line += name;
    for (const std::string& value : values) {
        line += ',';
        line += value;
    }
    line += kLineEnd;
    return line;
}

bool sameWord(std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    for (std::size_t k = 0; k < a.size(); ++k) {
        if (lower(a[k]) != lower(b[k])) return false;
    }
    return true;
}

std::optional<std::string> LineReader::line() {
    // A '\n' that followed the previous line's '\r' belongs to no line.
    if (!buffer_.empty() && buffer_.front() == '\n') buffer_.erase(0, 1);
    const std::size_t end = buffer_.find(kLineEnd);
    if (end == std::string::npos) return std::nullopt;
    std::string out = buffer_.substr(0, end);
    buffer_.erase(0, end + 1);
    return out;
}

std::optional<double> secondsOfTimeRange(std::string_view text) {
    const std::size_t space = text.find(' ');
    if (space == std::string_view::npos) return std::nullopt;
    const std::string number(text.substr(0, space));
    std::string_view unit = text.substr(space + 1);
    if (unit == "\xC2\xB5s") unit = "us";  // µs
    char* end = nullptr;
    const double value = std::strtod(number.c_str(), &end);
    if (number.empty() || end != number.c_str() + number.size() || !std::isfinite(value)) {
        return std::nullopt;
    }
    for (const TimeUnit& known : kTimeUnits) {
        if (unit == known.spelling) return value * known.seconds;
    }
    return std::nullopt;
}

std::string spellTimeRange(double seconds) {
    const TimeUnit* unit = &kTimeUnits[std::size(kTimeUnits) - 1];
    for (const TimeUnit& candidate : kTimeUnits) {
        if (std::fabs(seconds / candidate.seconds) >= 1.0 - 1e-9) {
            unit = &candidate;
            break;
        }
    }
    char text[40];
    std::snprintf(text, sizeof text, "%.6g %s", seconds / unit->seconds,
                  std::string(unit->spelling).c_str());
    return text;
}

}  // namespace cup::sim::remoteex

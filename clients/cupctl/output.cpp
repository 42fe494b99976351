#include "output.h"

#include <algorithm>
#include <cstdio>

namespace cup::cupctl {

using nlohmann::json;

std::string number(const json& value, int digits) {
    if (!value.is_number()) return "n/a";
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, value.get<double>());
    return buffer;
}

std::string fixed(const json& value, int decimals) {
    if (!value.is_number()) return "n/a";
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value.get<double>());
    return buffer;
}

std::string scalar(const json& value) {
    if (value.is_string()) return value.get<std::string>();
    if (value.is_number_integer()) return value.dump();
    if (value.is_number()) return number(value);
    if (value.is_null()) return "n/a";
    return value.dump();
}

void appendItem(std::string& list, const std::string& separator, const std::string& item) {
    if (!list.empty()) list += separator;
    list += item;
}

namespace {

bool isShortArray(const json& value) {
    return value.is_array() && value.size() <= 8 &&
           std::all_of(value.begin(), value.end(), [](const json& v) { return v.is_primitive(); });
}

}  // namespace

void printFields(std::ostream& out, const json& object, int indent) {
    if (!object.is_object()) {
        out << std::string(static_cast<std::size_t>(indent), ' ') << object.dump() << "\n";
        return;
    }
    std::size_t width = 0;
    for (const auto& [key, value] : object.items()) width = std::max(width, key.size());
    const std::string pad(static_cast<std::size_t>(indent), ' ');
    for (const auto& [key, value] : object.items()) {
        out << pad << key;
        if (value.is_object() && !value.empty()) {
            out << "\n";
            printFields(out, value, indent + 2);
            continue;
        }
        out << std::string(width - key.size() + 2, ' ');
        if (value.is_array() && !isShortArray(value)) {
            out << "[" << value.size() << " values]\n";
            continue;
        }
        if (value.is_array()) {
            std::string items;
            for (const auto& v : value) appendItem(items, ", ", scalar(v));
            out << "[" << items << "]\n";
            continue;
        }
        out << scalar(value) << "\n";
    }
}

void printResult(std::ostream& out, const json& result, bool asJson) {
    if (asJson) {
        out << result.dump() << "\n";
    } else if (result.is_object()) {
        printFields(out, result);
    } else {
        out << result.dump(2) << "\n";
    }
}

}  // namespace cup::cupctl

#pragma once
// What cup-bench's report commands share: JSON numbers that stay valid JSON when a figure is
// missing, and the comma-separated name lists their options take.

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace cup::bench {

// NaN or ±∞ (a figure that was not measured) as null.
inline nlohmann::json number(double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// "a,b,,c" → {a, b, c}.
inline std::vector<std::string> splitNames(const std::string& text) {
    std::vector<std::string> names;
    std::stringstream in(text);
    std::string name;
    while (std::getline(in, name, ',')) {
        if (!name.empty()) names.push_back(name);
    }
    return names;
}

}  // namespace cup::bench

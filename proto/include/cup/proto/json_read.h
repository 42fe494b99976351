#pragma once
// Checked reads of JSON that cupd did not just validate: stored records, shot summaries read
// back from disk, instruments' replies. nlohmann's value() throws on a null or mistyped value
// and const operator[] on a missing key is undefined behaviour; these never throw and say
// "absent" for anything that is not of the asked type.
// Pure functions.

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace cup::proto {

using Json = nlohmann::json;

// The member, or nullptr when `object` is not an object or lacks `key`.
inline const Json* member(const Json& object, std::string_view key) {
    if (!object.is_object()) return nullptr;
    auto it = object.find(key);
    return it == object.end() ? nullptr : &*it;
}

// The member when it is an object, else an empty object (a summary's "reconstruction" is null
// for a shot taken with reconstruct false).
inline const Json& objectAt(const Json& object, std::string_view key) {
    static const Json kEmpty = Json::object();
    const Json* m = member(object, key);
    return m != nullptr && m->is_object() ? *m : kEmpty;
}

inline std::optional<double> numberAt(const Json& object, std::string_view key) {
    const Json* m = member(object, key);
    if (m == nullptr || !m->is_number()) return std::nullopt;
    return m->get<double>();
}

// A whole number within [lo, hi]; absent for fractions, other types and values outside.
inline std::optional<std::int64_t> integerAt(const Json& object, std::string_view key,
                                             std::int64_t lo = std::numeric_limits<std::int64_t>::min(),
                                             std::int64_t hi = std::numeric_limits<std::int64_t>::max()) {
    const Json* m = member(object, key);
    if (m == nullptr || !m->is_number()) return std::nullopt;
    if (m->is_number_float()) {
        const double v = m->get<double>();
        if (!std::isfinite(v) || v != std::floor(v) || v < static_cast<double>(lo) ||
            v > static_cast<double>(hi)) {
            return std::nullopt;
        }
        return static_cast<std::int64_t>(v);
    }
    if (m->is_number_unsigned() &&
        m->get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
        return std::nullopt;
    }
    const std::int64_t v = m->get<std::int64_t>();
    if (v < lo || v > hi) return std::nullopt;
    return v;
}

inline std::optional<std::string> stringAt(const Json& object, std::string_view key) {
    const Json* m = member(object, key);
    if (m == nullptr || !m->is_string()) return std::nullopt;
    return m->get<std::string>();
}

inline std::optional<bool> booleanAt(const Json& object, std::string_view key) {
    const Json* m = member(object, key);
    if (m == nullptr || !m->is_boolean()) return std::nullopt;
    return m->get<bool>();
}

// The member as it is (any type), or null when absent.
inline Json valueAt(const Json& object, std::string_view key) {
    const Json* m = member(object, key);
    return m == nullptr ? Json() : *m;
}

}  // namespace cup::proto

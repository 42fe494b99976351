#include <cup/drivers/device_config_fields.h>

#include <cmath>
#include <cstdio>
#include <limits>

namespace cup::drivers {

namespace {

using Json = nlohmann::json;

std::string number(double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.10g", v);
    return buffer;
}

std::string joined(std::initializer_list<std::string_view> names) {
    std::string out;
    for (std::string_view n : names) {
        if (!out.empty()) out += ", ";
        out += n;
    }
    return out;
}

std::string fieldIn(const std::string& where, std::string_view key) {
    return where.empty() ? std::string(key) : where + "." + std::string(key);
}

}  // namespace

Expected<ConfigFields> ConfigFields::open(const Json& value, std::string where,
                                          std::initializer_list<std::string_view> known) {
    if (!value.is_object()) {
        return Error::invalidParams(where, "an object", value.dump(),
                                    "config " + where + " must be an object, got " + value.dump());
    }
    for (const auto& [key, ignored] : value.items()) {
        if (!key.empty() && key.front() == '$') continue;
        bool found = false;
        for (std::string_view k : known) found = found || k == key;
        if (!found) {
            const std::string field = fieldIn(where, key);
            return Error::invalidParams(
                field, "one of " + joined(known), std::string("unknown key"),
                "unknown config key '" + field + "'; known keys here: " + joined(known));
        }
    }
    return ConfigFields(value, std::move(where));
}

std::string ConfigFields::field(std::string_view key) const { return fieldIn(where_, key); }

bool ConfigFields::has(std::string_view key) const { return object_->contains(std::string(key)); }

const Json& ConfigFields::raw(std::string_view key) const { return object_->at(std::string(key)); }

Error ConfigFields::bad(std::string_view key, const std::string& expected) const {
    const std::string got = raw(key).dump();
    return Error::invalidParams(
        field(key), expected, got,
        "invalid " + field(key) + ": expected " + expected + ", got " + got);
}

Status ConfigFields::read(std::string_view key, double& target, double min, double max) const {
    if (!has(key)) return ok();
    const Json& v = raw(key);
    const std::string expected = "a number from " + number(min) + " to " + number(max);
    if (!v.is_number()) return bad(key, expected);
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < min || d > max) return bad(key, expected);
    target = d;
    return ok();
}

Status ConfigFields::read(std::string_view key, std::int64_t& target, std::int64_t min,
                          std::int64_t max) const {
    if (!has(key)) return ok();
    const Json& v = raw(key);
    const std::string expected =
        "a whole number from " + std::to_string(min) + " to " + std::to_string(max);
    if (!v.is_number_integer()) return bad(key, expected);
    if (v.is_number_unsigned() &&
        v.get<std::uint64_t>() >
            static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
        return bad(key, expected);
    }
    const auto i = v.get<std::int64_t>();
    if (i < min || i > max) return bad(key, expected);
    target = i;
    return ok();
}

Status ConfigFields::read(std::string_view key, int& target, std::int64_t min,
                          std::int64_t max) const {
    std::int64_t value = target;
    CUP_TRY(read(key, value, min, max));
    target = static_cast<int>(value);
    return ok();
}

Status ConfigFields::read(std::string_view key, std::uint64_t& target) const {
    if (!has(key)) return ok();
    const Json& v = raw(key);
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() >= 0)) {
        return bad(key, "a whole number ≥ 0");
    }
    target = v.get<std::uint64_t>();
    return ok();
}

Status ConfigFields::read(std::string_view key, std::size_t& target, std::size_t min,
                          std::size_t max) const {
    std::int64_t value = static_cast<std::int64_t>(target);
    CUP_TRY(read(key, value, static_cast<std::int64_t>(min), static_cast<std::int64_t>(max)));
    target = static_cast<std::size_t>(value);
    return ok();
}

Status ConfigFields::read(std::string_view key, std::uint16_t& target, std::uint16_t min,
                          std::uint16_t max) const {
    std::int64_t value = target;
    CUP_TRY(read(key, value, min, max));
    target = static_cast<std::uint16_t>(value);
    return ok();
}

Status ConfigFields::read(std::string_view key, bool& target) const {
    if (!has(key)) return ok();
    if (!raw(key).is_boolean()) return bad(key, "true or false");
    target = raw(key).get<bool>();
    return ok();
}

Status ConfigFields::read(std::string_view key, std::string& target) const {
    if (!has(key)) return ok();
    if (!raw(key).is_string()) return bad(key, "a string");
    target = raw(key).get<std::string>();
    return ok();
}

Status ConfigFields::read(std::string_view key, std::optional<double>& target, double min,
                          double max) const {
    if (!has(key)) return ok();
    double value = 0;
    CUP_TRY(read(key, value, min, max));
    target = value;
    return ok();
}

Status ConfigFields::read(std::string_view key, std::optional<int>& target, std::int64_t min,
                          std::int64_t max) const {
    if (!has(key)) return ok();
    int value = 0;
    CUP_TRY(read(key, value, min, max));
    target = value;
    return ok();
}

Status ConfigFields::readChoice(std::string_view key, std::string& target,
                                std::initializer_list<std::string_view> choices) const {
    if (!has(key)) return ok();
    const Json& v = raw(key);
    if (v.is_string()) {
        for (std::string_view c : choices) {
            if (v.get<std::string>() == c) {
                target = std::string(c);
                return ok();
            }
        }
    }
    return bad(key, "one of " + joined(choices));
}

Status ConfigFields::readList(std::string_view key, std::size_t count, double min, double max,
                              std::vector<double>& values) const {
    const Json& v = raw(key);
    const std::string expected = "a list of " + std::to_string(count) + " numbers from " +
                                 number(min) + " to " + number(max);
    if (!v.is_array() || v.size() != count) return bad(key, expected);
    values.clear();
    for (const Json& item : v) {
        if (!item.is_number()) return bad(key, expected);
        const double d = item.get<double>();
        if (!std::isfinite(d) || d < min || d > max) return bad(key, expected);
        values.push_back(d);
    }
    return ok();
}

Status ConfigFields::readHex16(std::string_view key, std::uint16_t& target) const {
    if (!has(key)) return ok();
    const Json& v = raw(key);
    const char* expected = "a 16-bit id: a number or a hex string such as \"0x0451\"";
    if (v.is_number_integer()) {
        std::uint16_t value = 0;
        if (auto read16 = read(key, value); !read16) return bad(key, expected);
        target = value;
        return ok();
    }
    if (!v.is_string()) return bad(key, expected);
    const std::string text = v.get<std::string>();
    const bool hex = text.size() > 2 && text.size() <= 6 && text[0] == '0' &&
                     (text[1] == 'x' || text[1] == 'X') &&
                     text.find_first_not_of("0123456789abcdefABCDEF", 2) == std::string::npos;
    if (!hex) return bad(key, expected);
    target = static_cast<std::uint16_t>(std::stoul(text.substr(2), nullptr, 16));
    return ok();
}

Expected<std::optional<ConfigFields>> ConfigFields::object(
    std::string_view key, std::initializer_list<std::string_view> known) const {
    if (!has(key)) return std::optional<ConfigFields>{};
    auto nested = open(raw(key), field(key), known);
    if (!nested) return fail(std::move(nested).error());
    return std::optional<ConfigFields>(std::move(*nested));
}

Error prefixField(Error error, const std::string& where) {
    if (where.empty()) return error;
    auto it = error.data.find("field");
    if (it == error.data.end() || !std::holds_alternative<std::string>(it->second)) return error;
    const std::string bare = std::get<std::string>(it->second);
    const std::string full = where + "." + bare;
    it->second = full;
    // Name the full key in the message too, where the message named the bare one.
    if (const auto at = error.message.find(bare); at != std::string::npos) {
        const bool alreadyFull =
            at >= where.size() + 1 &&
            error.message.compare(at - where.size() - 1, where.size() + 1, where + ".") == 0;
        if (!alreadyFull) error.message.replace(at, bare.size(), full);
    } else {
        error.message = full + ": " + error.message;
    }
    return error;
}

}  // namespace cup::drivers

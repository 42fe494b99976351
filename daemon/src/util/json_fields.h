#pragma once
// Strict reading of a JSON object of settings: every key must be one the caller knows, every
// value of the expected type and range; the first problem is −32602 naming the field
// (`where.key`), what was expected and what came. Used for devices.configure, source.configure
// and the config blocks the daemon reads itself.

#include <cmath>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

namespace cup::daemon {

class JsonFields {
public:
    JsonFields(const nlohmann::json& object, std::string where)
        : object_(object), where_(std::move(where)) {}

    // Fails when `object` is not an object or has a key outside `known`.
    Status check(const std::set<std::string>& known) const {
        if (!object_.is_object()) {
            return Error::invalidParams(where_.empty() ? "settings" : where_, "an object",
                                        object_.dump());
        }
        for (const auto& [key, value] : object_.items()) {
            if (known.count(key) == 0) {
                std::string names;
                for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
                return Error::invalidParams(field(key), "one of " + names, std::string("unknown key"),
                                            "unknown key '" + field(key) + "'; known keys: " + names);
            }
        }
        return ok();
    }

    bool has(const std::string& key) const { return object_.contains(key); }

    Expected<double> number(const std::string& key, double min, double max) const {
        const auto& v = object_.at(key);
        if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < min ||
            v.get<double>() > max) {
            return Error::invalidParams(field(key),
                                        "a number from " + fmt(min) + " to " + fmt(max), v.dump());
        }
        return v.get<double>();
    }
    Expected<int> integer(const std::string& key, long long min, long long max) const {
        const auto& v = object_.at(key);
        if (!v.is_number_integer() || v.get<long long>() < min || v.get<long long>() > max) {
            return Error::invalidParams(field(key),
                                        "a whole number from " + std::to_string(min) + " to " +
                                            std::to_string(max),
                                        v.dump());
        }
        return static_cast<int>(v.get<long long>());
    }
    Expected<bool> boolean(const std::string& key) const {
        const auto& v = object_.at(key);
        if (!v.is_boolean()) return Error::invalidParams(field(key), "true or false", v.dump());
        return v.get<bool>();
    }
    Expected<std::string> text(const std::string& key) const {
        const auto& v = object_.at(key);
        if (!v.is_string()) return Error::invalidParams(field(key), "a string", v.dump());
        return v.get<std::string>();
    }
    Expected<std::string> choice(const std::string& key,
                                 const std::vector<std::string>& choices) const {
        const auto& v = object_.at(key);
        std::string names;
        for (const auto& c : choices) names += (names.empty() ? "" : ", ") + c;
        if (v.is_string()) {
            for (const auto& c : choices) {
                if (v.get<std::string>() == c) return c;
            }
        }
        return Error::invalidParams(field(key), "one of " + names, v.dump());
    }

    std::string field(const std::string& key) const {
        return where_.empty() ? key : where_ + "." + key;
    }

private:
    static std::string fmt(double v) {
        nlohmann::json j = v;
        return j.dump();
    }
    const nlohmann::json& object_;
    std::string where_;
};

}  // namespace cup::daemon

#pragma once
// Strict reading of one JSON config object, shared by the device-config parser and the
// simulated lab's config (sim/): a key outside the known set, a value of the wrong type or out
// of range is invalid_params naming the key as `where.key` and saying what is expected — a typo
// must never fall back to a default silently. A key that is absent leaves the target alone, so
// the caller's defaults stand. Neither thread-safe nor thread-bound (it refers to its JSON).

#include <array>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

namespace cup::drivers {

class ConfigFields {
public:
    // Fails unless `value` is an object whose keys are all in `known` (keys starting with '$',
    // such as "$comment", are always allowed).
    static Expected<ConfigFields> open(const nlohmann::json& value, std::string where,
                                       std::initializer_list<std::string_view> known);

    const std::string& where() const { return where_; }
    std::string field(std::string_view key) const;  // "where.key"
    bool has(std::string_view key) const;
    const nlohmann::json& raw(std::string_view key) const;  // the key must be present

    // Each reads `key` into `target` when present; the bounds are inclusive.
    Status read(std::string_view key, double& target, double min, double max) const;
    Status read(std::string_view key, int& target, std::int64_t min, std::int64_t max) const;
    Status read(std::string_view key, std::int64_t& target, std::int64_t min,
                std::int64_t max) const;
    Status read(std::string_view key, std::uint64_t& target) const;
    Status read(std::string_view key, std::size_t& target, std::size_t min, std::size_t max) const;
    Status read(std::string_view key, std::uint16_t& target, std::uint16_t min = 0,
                std::uint16_t max = 65535) const;
    Status read(std::string_view key, bool& target) const;
    Status read(std::string_view key, std::string& target) const;
    Status read(std::string_view key, std::optional<double>& target, double min, double max) const;
    Status read(std::string_view key, std::optional<int>& target, std::int64_t min,
                std::int64_t max) const;
    // One of `choices`, exactly as spelled.
    Status readChoice(std::string_view key, std::string& target,
                      std::initializer_list<std::string_view> choices) const;
    // A fixed-length list of numbers, each within the bounds ([x, y], [row, column], …).
    template <std::size_t N>
    Status readArray(std::string_view key, std::array<double, N>& target, double min,
                     double max) const {
        if (!has(key)) return ok();
        std::vector<double> values;
        CUP_TRY(readList(key, N, min, max, values));
        for (std::size_t k = 0; k < N; ++k) target[k] = values[k];
        return ok();
    }
    // A 16-bit identifier given as a number or as a hex string ("0x0451").
    Status readHex16(std::string_view key, std::uint16_t& target) const;
    // A nested object with its own known keys; nullopt when absent.
    Expected<std::optional<ConfigFields>> object(
        std::string_view key, std::initializer_list<std::string_view> known) const;

private:
    ConfigFields(const nlohmann::json& object, std::string where)
        : object_(&object), where_(std::move(where)) {}
    Status readList(std::string_view key, std::size_t count, double min, double max,
                    std::vector<double>& values) const;
    Error bad(std::string_view key, const std::string& expected) const;

    const nlohmann::json* object_;
    std::string where_;
};

// The error `error` with its field (and message) prefixed by `where.`: for validators that
// name bare keys (sim::validate(WorldConfig) says "ellipticity", the config says
// "simulator.world.ellipticity").
Error prefixField(Error error, const std::string& where);

}  // namespace cup::drivers

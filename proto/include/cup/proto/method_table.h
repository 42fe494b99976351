#pragma once
// The one method table: what dispatches a call is also what `rpc.discover` (OpenRPC) and
// `system.methods` describe, so the description can never drift from the behaviour.
// Build it once at start-up; afterwards it is read-only and safe to share between threads.

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

namespace cup::proto {

using Json = nlohmann::json;

enum class Role { kObserver = 0, kOperator = 1, kAdmin = 2 };
const char* toString(Role role);
std::optional<Role> roleFromString(const std::string& name);

struct ParamSpec {
    std::string name;
    Json schema;  // a JSON Schema (draft-07 subset: type, enum, minimum, maximum, items, …)
    bool required = false;
    std::string description;
};

struct MethodSpec {
    std::string name;
    Role role = Role::kObserver;
    std::string summary;
    std::vector<ParamSpec> params;
    Json resultSchema = Json::object();
    std::string resultName = "result";
};

// Validated params: by-name (objects) or by-position (arrays, in ParamSpec order) both end up
// as an object keyed by name.
class Params {
public:
    explicit Params(Json object) : values_(std::move(object)) {}
    bool has(const std::string& name) const { return values_.contains(name); }
    const Json& raw() const { return values_; }
    const Json& at(const std::string& name) const { return values_.at(name); }
    template <typename T>
    T value(const std::string& name, T fallback) const {
        return has(name) ? values_.at(name).get<T>() : fallback;
    }

private:
    Json values_;
};

// Checks `params` (object, array or null) against the method's ParamSpecs: unknown names,
// missing required ones and values that break their schema are −32602 with `data` naming the
// field, the expected form and what came.
Expected<Params> validateParams(const MethodSpec& spec, const Json& params);

// Checks one value against a schema subset; `field` names it in the error.
Status checkAgainstSchema(const std::string& field, const Json& schema, const Json& value);

template <typename Context>
class MethodTable {
public:
    using Handler = std::function<Expected<Json>(Context&, const Params&)>;
    struct Entry {
        MethodSpec spec;
        Handler handler;
    };

    void add(MethodSpec spec, Handler handler) {
        std::string name = spec.name;
        entries_.insert_or_assign(std::move(name), Entry{std::move(spec), std::move(handler)});
    }
    const Entry* find(const std::string& name) const {
        auto it = entries_.find(name);
        return it == entries_.end() ? nullptr : &it->second;
    }
    std::vector<const MethodSpec*> specs() const {
        std::vector<const MethodSpec*> out;
        for (const auto& [name, entry] : entries_) out.push_back(&entry.spec);
        return out;
    }

private:
    std::map<std::string, Entry> entries_;
};

// The OpenRPC 1.2 document of the given methods (valid against the OpenRPC meta-schema).
Json openRpcDocument(const std::vector<const MethodSpec*>& methods, const std::string& title,
                     const std::string& version);
// `system.methods`: [{name, role, params, description}].
Json methodSummaries(const std::vector<const MethodSpec*>& methods);

// Schema builders for the common cases, so that the method table reads like API.md.
namespace schema {
Json number(std::optional<double> minimum = std::nullopt, std::optional<double> maximum = std::nullopt);
Json integer(std::optional<double> minimum = std::nullopt, std::optional<double> maximum = std::nullopt);
// Every string of the API has a documented maximum length (rpc.discover shows it): free text
// from a peer who never logs in must not grow the daemon's memory or files without bound.
inline constexpr std::size_t kMaxTextLength = 256;  // labels, owners: free text
inline constexpr std::size_t kMaxIdLength = 64;     // shot, sweep and job ids; topics
Json string(std::size_t maxLength = kMaxTextLength);
Json boolean();
Json oneOf(const std::vector<std::string>& choices);
Json arrayOf(Json items, std::optional<std::size_t> maxItems = std::nullopt);
Json object();
}  // namespace schema

}  // namespace cup::proto

#include <cup/proto/method_table.h>

#include <cmath>

namespace cup::proto {

const char* toString(Role role) {
    switch (role) {
        case Role::kObserver: return "observer";
        case Role::kOperator: return "operator";
        case Role::kAdmin: return "admin";
    }
    return "observer";
}

std::optional<Role> roleFromString(const std::string& name) {
    if (name == "observer") return Role::kObserver;
    if (name == "operator") return Role::kOperator;
    if (name == "admin") return Role::kAdmin;
    return std::nullopt;
}

namespace {

std::string describeValue(const Json& v) {
    std::string text = v.dump();
    if (text.size() > 80) {
        // Cut at a character boundary: half a UTF-8 sequence in the message would make the
        // response itself unprintable (dump() throws), which stopped the io thread. Found while
        // writing tests/fuzz; its seed invalid_params_long_utf8 keeps the case covered.
        std::size_t cut = 77;
        while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0u) == 0x80u) --cut;
        text = text.substr(0, cut) + "...";
    }
    return text + " (" + v.type_name() + ")";
}

std::string expectedText(const Json& s) {
    if (s.contains("enum")) {
        std::string choices;
        for (const auto& c : s["enum"]) choices += (choices.empty() ? "" : ", ") + c.dump();
        return "one of " + choices;
    }
    std::string type = s.value("type", std::string("any value"));
    if (type == "integer") type = "an integer";
    else if (type == "number") type = "a number";
    else if (type == "string") type = "a string";
    else if (type == "boolean") type = "true or false";
    else if (type == "array") type = "an array";
    else if (type == "object") type = "an object";
    if (s.contains("minimum") && s.contains("maximum")) {
        type += " from " + s["minimum"].dump() + " to " + s["maximum"].dump();
    } else if (s.contains("minimum")) {
        type += " ≥ " + s["minimum"].dump();
    } else if (s.contains("maximum")) {
        type += " ≤ " + s["maximum"].dump();
    }
    return type;
}

Error mismatch(const std::string& field, const Json& schema, const Json& value) {
    return Error::invalidParams(field, expectedText(schema), describeValue(value));
}

}  // namespace

Status checkAgainstSchema(const std::string& field, const Json& s, const Json& value) {
    if (s.contains("enum")) {
        for (const auto& choice : s["enum"]) {
            if (choice == value) return ok();
        }
        return mismatch(field, s, value);
    }
    const std::string type = s.value("type", std::string());
    if (type == "number" || type == "integer") {
        if (!value.is_number()) return mismatch(field, s, value);
        const double v = value.get<double>();
        if (!std::isfinite(v)) return mismatch(field, s, value);
        if (type == "integer" && v != std::floor(v)) return mismatch(field, s, value);
        if (s.contains("minimum") && v < s["minimum"].get<double>()) return mismatch(field, s, value);
        if (s.contains("maximum") && v > s["maximum"].get<double>()) return mismatch(field, s, value);
        return ok();
    }
    if (type == "string") {
        if (!value.is_string()) return mismatch(field, s, value);
        if (s.contains("maxLength")) {
            // JSON Schema counts characters: UTF-8 lead bytes, not continuation bytes.
            const auto& text = value.get_ref<const std::string&>();
            std::size_t characters = 0;
            for (const char c : text) characters += (static_cast<unsigned char>(c) & 0xC0u) != 0x80u ? 1 : 0;
            const auto limit = s["maxLength"].get<std::size_t>();
            if (characters > limit) {
                return Error::invalidParams(field, "a string of at most " + std::to_string(limit) + " characters",
                                            static_cast<std::int64_t>(characters),
                                            field + " is " + std::to_string(characters) +
                                                " characters long; the most it may be is " +
                                                std::to_string(limit));
            }
        }
    }
    if (type == "boolean" && !value.is_boolean()) return mismatch(field, s, value);
    if (type == "object" && !value.is_object()) return mismatch(field, s, value);
    if (type == "array") {
        if (!value.is_array()) return mismatch(field, s, value);
        if (s.contains("maxItems") && value.size() > s["maxItems"].get<std::size_t>()) {
            return Error::invalidParams(field,
                                        "at most " + s["maxItems"].dump() + " elements",
                                        static_cast<std::int64_t>(value.size()));
        }
        if (s.contains("items")) {
            for (std::size_t k = 0; k < value.size(); ++k) {
                CUP_TRY(checkAgainstSchema(field + "[" + std::to_string(k) + "]", s["items"],
                                           value[k]));
            }
        }
    }
    return ok();
}

Expected<Params> validateParams(const MethodSpec& spec, const Json& params) {
    Json byName = Json::object();
    if (params.is_array()) {
        if (params.size() > spec.params.size()) {
            return Error::invalidParams("params",
                                        "at most " + std::to_string(spec.params.size()) +
                                            " positional parameters for " + spec.name,
                                        static_cast<std::int64_t>(params.size()));
        }
        for (std::size_t k = 0; k < params.size(); ++k) byName[spec.params[k].name] = params[k];
    } else if (params.is_object()) {
        byName = params;
    } else if (!params.is_null()) {
        return Error::invalidParams("params", "an object or an array", describeValue(params));
    }
    for (const auto& [name, value] : byName.items()) {
        const ParamSpec* known = nullptr;
        for (const auto& p : spec.params) {
            if (p.name == name) known = &p;
        }
        if (known == nullptr) {
            std::string names;
            for (const auto& p : spec.params) names += (names.empty() ? "" : ", ") + p.name;
            return Error::invalidParams(
                name, names.empty() ? "no parameters" : "one of " + names, std::string("unknown"),
                "unknown parameter '" + name + "' for " + spec.name +
                    (names.empty() ? " (it takes none)" : "; it takes " + names));
        }
        CUP_TRY(checkAgainstSchema(name, known->schema, value));
    }
    for (const auto& p : spec.params) {
        if (p.required && !byName.contains(p.name)) {
            return Error::invalidParams(p.name, expectedText(p.schema), std::string("nothing"),
                                        spec.name + " needs '" + p.name + "' (" +
                                            expectedText(p.schema) + ")");
        }
    }
    return Params(std::move(byName));
}

Json openRpcDocument(const std::vector<const MethodSpec*>& methods, const std::string& title,
                     const std::string& version) {
    Json list = Json::array();
    for (const MethodSpec* m : methods) {
        Json params = Json::array();
        for (const auto& p : m->params) {
            Json d = {{"name", p.name}, {"schema", p.schema}, {"required", p.required}};
            if (!p.description.empty()) d["description"] = p.description;
            params.push_back(std::move(d));
        }
        Json method = {
            {"name", m->name},
            {"summary", m->summary},
            {"params", std::move(params)},
            {"paramStructure", "either"},
            {"result", {{"name", m->resultName}, {"schema", m->resultSchema}}},
            {"x-role", toString(m->role)},
        };
        list.push_back(std::move(method));
    }
    return {
        {"openrpc", "1.2.6"},
        {"info", {{"title", title}, {"version", version}}},
        {"methods", std::move(list)},
    };
}

Json methodSummaries(const std::vector<const MethodSpec*>& methods) {
    Json out = Json::array();
    for (const MethodSpec* m : methods) {
        Json params = Json::array();
        for (const auto& p : m->params) params.push_back(p.name);
        out.push_back({{"name", m->name},
                       {"role", toString(m->role)},
                       {"params", std::move(params)},
                       {"description", m->summary}});
    }
    return out;
}

namespace schema {

Json number(std::optional<double> minimum, std::optional<double> maximum) {
    Json s = {{"type", "number"}};
    if (minimum) s["minimum"] = *minimum;
    if (maximum) s["maximum"] = *maximum;
    return s;
}

Json integer(std::optional<double> minimum, std::optional<double> maximum) {
    Json s = {{"type", "integer"}};
    if (minimum) s["minimum"] = *minimum;
    if (maximum) s["maximum"] = *maximum;
    return s;
}

Json string(std::size_t maxLength) { return {{"type", "string"}, {"maxLength", maxLength}}; }
Json boolean() { return {{"type", "boolean"}}; }

Json oneOf(const std::vector<std::string>& choices) {
    return {{"type", "string"}, {"enum", choices}};
}

Json arrayOf(Json items, std::optional<std::size_t> maxItems) {
    Json s = {{"type", "array"}, {"items", std::move(items)}};
    if (maxItems) s["maxItems"] = *maxItems;
    return s;
}

Json object() { return {{"type", "object"}}; }

}  // namespace schema

}  // namespace cup::proto

#include <cup/proto/jsonrpc.h>

#include <algorithm>

namespace cup::proto {

namespace {

Error invalidRequest(const std::string& field, const std::string& expected, const std::string& got) {
    Error e{ErrorCode::kInvalidRequest,
            "invalid request: " + field + " must be " + expected + " (got " + got + ")",
            {}};
    e.data["field"] = field;
    e.data["expected"] = expected;
    e.data["got"] = got;
    return e;
}

std::string typeName(const Json& j) { return j.type_name(); }

ParsedCall parseCall(const Json& j) {
    ParsedCall call;
    // The id to answer with: the request's own when it is a valid id, else null.
    Json replyId = nullptr;
    if (j.is_object() && j.contains("id") &&
        (j["id"].is_string() || j["id"].is_number() || j["id"].is_null())) {
        replyId = j["id"];
    }
    auto reject = [&](const Error& e) {
        call.errorResponse = makeError(replyId, e);
        return call;
    };
    if (!j.is_object()) return reject(invalidRequest("request", "an object", typeName(j)));
    if (!j.contains("jsonrpc") || j["jsonrpc"] != "2.0") {
        return reject(invalidRequest("jsonrpc", "\"2.0\"",
                                     j.contains("jsonrpc") ? j["jsonrpc"].dump() : "nothing"));
    }
    if (!j.contains("method") || !j["method"].is_string()) {
        return reject(invalidRequest("method", "a string",
                                     j.contains("method") ? typeName(j["method"]) : "nothing"));
    }
    if (j.contains("id") && !(j["id"].is_string() || j["id"].is_number() || j["id"].is_null())) {
        return reject(invalidRequest("id", "a string, a number or null", typeName(j["id"])));
    }
    if (j.contains("params") && !(j["params"].is_object() || j["params"].is_array())) {
        return reject(invalidRequest("params", "an object or an array", typeName(j["params"])));
    }
    Request r;
    r.isNotification = !j.contains("id");
    r.id = r.isNotification ? Json(nullptr) : j["id"];
    r.method = j["method"].get<std::string>();
    r.params = j.contains("params") ? j["params"] : Json(nullptr);
    call.request = std::move(r);
    return call;
}

}  // namespace

ParsedMessage parseMessage(const std::string& line) {
    ParsedMessage message;
    // The parser itself is iterative; the callback drops every container beyond the limit as it
    // is read, so that nothing recursive ever meets a deep value.
    int deepest = 0;
    auto depthGuard = [&deepest](int depth, Json::parse_event_t event, Json&) {
        if (event != Json::parse_event_t::object_start &&
            event != Json::parse_event_t::array_start) {
            return true;
        }
        deepest = std::max(deepest, depth + 1);
        return depth < kMaxNestingDepth;
    };
    Json j = Json::parse(line, depthGuard, /*allow_exceptions=*/false);
    if (j.is_discarded()) {
        Error e{ErrorCode::kParseError,
                "parse error: the message is not valid JSON; send one JSON-RPC object per line",
                {}};
        message.errorResponse = makeError(nullptr, e);
        return message;
    }
    if (deepest > kMaxNestingDepth) {
        message.errorResponse = makeError(
            nullptr, invalidRequest("request",
                                    "JSON nested at most " + std::to_string(kMaxNestingDepth) +
                                        " levels deep",
                                    std::to_string(deepest) + " levels"));
        return message;
    }
    if (j.is_array()) {
        message.isBatch = true;
        if (j.empty()) {
            message.errorResponse =
                makeError(nullptr, invalidRequest("batch", "a non-empty array", "[]"));
            return message;
        }
        for (const Json& element : j) message.calls.push_back(parseCall(element));
        return message;
    }
    message.calls.push_back(parseCall(j));
    return message;
}

Json toJson(const ErrorData& data) {
    Json out = Json::object();
    for (const auto& [name, value] : data) {
        // clang 14 cannot capture a structured binding in a lambda (the fuzz build uses it).
        std::visit(
            [&out, &key = name](const auto& v) {
                using V = std::decay_t<decltype(v)>;
                if constexpr (std::is_same_v<V, std::monostate>) {
                    out[key] = nullptr;
                } else if constexpr (std::is_same_v<V, double>) {
                    // JSON has no NaN/Inf: say what it was.
                    out[key] = std::isfinite(v) ? Json(v) : Json(toString(ErrorValue{v}));
                } else {
                    out[key] = v;
                }
            },
            value);
    }
    return out;
}

Json errorObject(const Error& error) {
    Json e = {{"code", static_cast<int>(error.code)}, {"message", error.message}};
    Json data = toJson(error.data);
    data["name"] = std::string(errorCodeName(error.code));
    e["data"] = std::move(data);
    return e;
}

Json makeResult(const Json& id, Json result) {
    return {{"jsonrpc", "2.0"}, {"id", id}, {"result", std::move(result)}};
}

Json makeError(const Json& id, const Error& error) {
    return {{"jsonrpc", "2.0"}, {"id", id}, {"error", errorObject(error)}};
}

Json makeNotification(const std::string& method, Json params) {
    return {{"jsonrpc", "2.0"}, {"method", method}, {"params", std::move(params)}};
}

std::string toText(const Json& value, int indent) {
    return value.dump(indent, ' ', false, Json::error_handler_t::replace);
}

}  // namespace cup::proto

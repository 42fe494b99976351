#pragma once
// JSON-RPC 2.0 messages (https://www.jsonrpc.org/specification) as cupd speaks them: requests,
// batches, notifications, responses and errors built from cup::Error. Pure functions.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/error.h>
#include <cup/core/expected.h>

namespace cup::proto {

using Json = nlohmann::json;

struct Request {
    Json id;             // string, number or null; absent for notifications
    bool isNotification = false;
    std::string method;
    Json params;         // object, array or null (absent)
};

// One parsed element of a message: a valid request, or the error response it earns.
struct ParsedCall {
    std::optional<Request> request;
    std::optional<Json> errorResponse;  // e.g. −32600 for an element that is no request
};

struct ParsedMessage {
    bool isBatch = false;
    std::vector<ParsedCall> calls;
    std::optional<Json> errorResponse;  // parse error or empty batch: the whole reply
};

// No message of the API nests anywhere near this deep. Deeper values are never built: copying,
// comparing or printing one recurses once per level, and a line of 16 MiB of '[' would
// overflow the io thread's stack (found while writing tests/fuzz).
inline constexpr int kMaxNestingDepth = 64;

// Parses one line. A JSON syntax error gives −32700; an invalid request −32600 with `data`
// naming the member at fault; a message nested deeper than kMaxNestingDepth −32600 as a whole.
ParsedMessage parseMessage(const std::string& line);

Json makeResult(const Json& id, Json result);
Json makeError(const Json& id, const Error& error);
// The `error` member of a response: {code, message, data}.
Json errorObject(const Error& error);
// cup::Error's detail as a JSON object.
Json toJson(const ErrorData& data);

// The one way a JSON value becomes text on the wire or on disk. A string that holds bytes that
// are not UTF-8 (an instrument's reply, a path) is written with U+FFFD in their place: the
// default dump() throws there, which once ended the thread that was answering.
std::string toText(const Json& value, int indent = -1);

// A server → client notification (no id).
Json makeNotification(const std::string& method, Json params);

}  // namespace cup::proto

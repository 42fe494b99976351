// libFuzzer target: bytes from a socket through LineFramer, parseMessage, validateParams and
// the response text, the path the daemon's io thread takes (Server → Dispatcher::handleLine).
// Whatever escapes here would stop the io thread or the daemon, so an exception, a sanitizer
// report or a broken invariant (CUP_FUZZ_CHECK) is a crash.
//
// The input is used as is, so that the seed corpus stays readable request lines: the framer's
// limit and the read sizes are derived from a hash of the input instead of from its bytes.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/proto/framing.h>
#include <cup/proto/jsonrpc.h>
#include <cup/proto/method_table.h>

namespace {

using cup::proto::Json;
using cup::proto::LineFramer;

#define CUP_FUZZ_CHECK(condition)                                                              \
    do {                                                                                       \
        if (!(condition)) {                                                                    \
            std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #condition); \
            std::abort();                                                                      \
        }                                                                                      \
    } while (false)

// A few methods shaped like API.md's, so that validation sees every kind of schema.
const std::vector<cup::proto::MethodSpec>& methods() {
    namespace schema = cup::proto::schema;
    using cup::proto::MethodSpec;
    using cup::proto::Role;
    static const std::vector<MethodSpec> specs = {
        {"system.info", Role::kObserver, "about the daemon", {}},
        {"model.theory",
         Role::kObserver,
         "theory",
         {{"l1", schema::integer(-50, 50), true, ""},
          {"l2", schema::integer(-50, 50), true, ""},
          {"delay_fs", schema::number(), true, ""},
          {"tau_ps", schema::number(0), false, ""},
          {"tau0_fs", schema::number(0), false, ""}}},
        {"shot.acquire",
         Role::kOperator,
         "one shot",
         {{"delay_fs", schema::number(-1e6, 1e6), false, ""},
          {"algorithm", schema::oneOf({"admm-tv", "gap-tv", "pnp-ffdnet"}), false, ""},
          {"iterations", schema::integer(1, 10000), false, ""},
          {"label", schema::string(), false, ""},
          {"wait", schema::boolean(), false, ""}}},
        {"events.subscribe",
         Role::kObserver,
         "events",
         {{"topics", schema::arrayOf(schema::string(), 64), true, ""}}},
        {"devices.configure",
         Role::kOperator,
         "settings",
         {{"name", schema::string(), true, ""}, {"settings", schema::object(), true, ""}}},
        {"sweep.start",
         Role::kOperator,
         "sweep",
         {{"delays_fs", schema::arrayOf(schema::number(-1e6, 1e6), 1000), false, ""}}},
    };
    return specs;
}

const cup::proto::MethodSpec* findMethod(const std::string& name) {
    for (const auto& m : methods()) {
        if (m.name == name) return &m;
    }
    return nullptr;
}

std::uint64_t fnv1a(std::string_view bytes) {
    std::uint64_t h = 1469598103934665603ull;
    for (const char c : bytes) {
        h ^= static_cast<unsigned char>(c);
        h *= 1099511628211ull;
    }
    return h;
}

// What the daemon writes back must be one line of valid JSON-RPC.
void checkResponse(const Json& response, const Json* requestId) {
    const std::string text = response.dump();  // throws on invalid UTF-8, as the daemon's would
    CUP_FUZZ_CHECK(text.find('\n') == std::string::npos);
    const Json back = Json::parse(text, nullptr, false);
    CUP_FUZZ_CHECK(!back.is_discarded());
    CUP_FUZZ_CHECK(back.is_object() && back.value("jsonrpc", "") == "2.0");
    CUP_FUZZ_CHECK(back.contains("id"));
    if (requestId != nullptr) CUP_FUZZ_CHECK(back["id"] == *requestId);
    CUP_FUZZ_CHECK(back.contains("result") != back.contains("error"));
    if (back.contains("error")) {
        const Json& e = back["error"];
        CUP_FUZZ_CHECK(e["code"].is_number_integer() && e["message"].is_string());
        CUP_FUZZ_CHECK(e["data"].is_object() && e["data"]["name"].is_string());
    }
}

void handleLine(const std::string& line) {
    cup::proto::ParsedMessage message = cup::proto::parseMessage(line);
    if (message.errorResponse) {
        checkResponse(*message.errorResponse, nullptr);
        return;
    }
    CUP_FUZZ_CHECK(!message.calls.empty());
    CUP_FUZZ_CHECK(message.isBatch || message.calls.size() == 1);
    Json batch = Json::array();
    for (const auto& call : message.calls) {
        CUP_FUZZ_CHECK(call.request.has_value() != call.errorResponse.has_value());
        if (call.errorResponse) {
            checkResponse(*call.errorResponse, nullptr);
            batch.push_back(*call.errorResponse);
            continue;
        }
        const cup::proto::Request& r = *call.request;
        CUP_FUZZ_CHECK(r.params.is_null() || r.params.is_object() || r.params.is_array());
        CUP_FUZZ_CHECK(r.id.is_null() || r.id.is_string() || r.id.is_number());
        const auto* spec = findMethod(r.method);
        if (spec == nullptr) continue;
        auto params = cup::proto::validateParams(*spec, r.params);
        Json response = params ? cup::proto::makeResult(r.id, params->raw())
                               : cup::proto::makeError(r.id, params.error());
        if (params) {
            for (const auto& p : spec->params) {
                if (p.required) CUP_FUZZ_CHECK(params->has(p.name));
            }
        }
        checkResponse(response, &r.id);
        if (!r.isNotification) batch.push_back(std::move(response));
    }
    const std::string batchText = batch.dump();
    CUP_FUZZ_CHECK(!batchText.empty());
}

std::vector<std::string> referenceLines(std::string_view text) {
    std::vector<std::string> lines;
    std::size_t start = 0;
    for (std::size_t nl = text.find('\n'); nl != std::string_view::npos;
         nl = text.find('\n', start)) {
        lines.emplace_back(text.substr(start, nl - start));
        start = nl + 1;
    }
    lines.emplace_back(text.substr(start));  // the unterminated rest, possibly empty
    return lines;
}

// Frames `text` as the server does (feed a read, then drain), with reads of varying size, and
// returns the complete lines. Checks them against a plain split: the same lines up to the first
// one over the limit, and overflow exactly when some line (or the unterminated rest) is over.
std::vector<std::string> frame(std::string_view text, std::size_t limit, std::uint64_t seed) {
    LineFramer framer(limit);
    std::vector<std::string> got;
    std::size_t offset = 0;
    while (offset < text.size() && !framer.overflowed()) {
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        const std::size_t chunk = 1 + static_cast<std::size_t>(seed >> 33) % 300;
        const std::string_view piece = text.substr(offset, chunk);
        offset += piece.size();
        if (!framer.feed(piece)) break;
        while (auto line = framer.nextLine()) got.push_back(std::move(*line));
    }

    const std::vector<std::string> expected = referenceLines(text);
    std::size_t firstTooLong = expected.size();
    for (std::size_t k = 0; k < expected.size(); ++k) {
        if (expected[k].size() > limit) {
            firstTooLong = k;
            break;
        }
    }
    const bool shouldOverflow = firstTooLong < expected.size();
    CUP_FUZZ_CHECK(framer.overflowed() == shouldOverflow);
    const std::size_t complete = expected.size() - 1;  // the last piece has no '\n'
    CUP_FUZZ_CHECK(got.size() == std::min(firstTooLong, complete));
    for (std::size_t k = 0; k < got.size(); ++k) {
        std::string want = expected[k];
        if (!want.empty() && want.back() == '\r') want.pop_back();
        CUP_FUZZ_CHECK(got[k] == want);
        CUP_FUZZ_CHECK(got[k].size() <= limit);
    }
    if (!shouldOverflow) CUP_FUZZ_CHECK(framer.buffered() == expected.back().size());
    return got;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const std::uint64_t seed = fnv1a(text);
    // A small limit, so that overflow is reached at every position of a line.
    (void)frame(text, 1 + static_cast<std::size_t>(seed % 257), seed);
    for (const std::string& line : frame(text, cup::proto::kDefaultLineLimit, seed >> 7)) {
        if (line.find_first_not_of(" \t") == std::string::npos) continue;  // as the server
        handleLine(line);
    }
    return 0;
}

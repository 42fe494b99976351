#include <cup/daemon/config.h>

#include <fstream>
#include <set>
#include <sstream>

#include "embedded_config.h"

namespace cup::daemon {

namespace {

using Json = nlohmann::json;

Status onlyKnownKeys(const Json& object, const std::string& where,
                     const std::set<std::string>& known) {
    for (const auto& [key, value] : object.items()) {
        if (known.count(key) == 0) {
            std::string names;
            for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
            const std::string field = where.empty() ? key : where + "." + key;
            return Error::invalidParams(field, "one of " + names, std::string("unknown key"),
                                        "unknown config key '" + field + "'; known keys here: " +
                                            names);
        }
    }
    return ok();
}

Status expectType(const Json& v, const std::string& field, Json::value_t type,
                  const char* expected) {
    const bool numberOk = type == Json::value_t::number_unsigned &&
                          (v.is_number_unsigned() ||
                           (v.is_number_integer() && v.get<std::int64_t>() >= 0));
    if (v.type() != type && !numberOk) {
        return Error::invalidParams(field, expected, v.dump());
    }
    return ok();
}

// A whole number in [lo, hi] at limits.<key>, when present; the error names the key and range.
template <typename T>
Status readLimit(const Json& limits, const char* key, std::uint64_t lo, std::uint64_t hi, T& out) {
    if (!limits.contains(key)) return ok();
    const Json& v = limits[key];
    const std::string field = std::string("limits.") + key;
    const std::string range = "a whole number from " + std::to_string(lo) + " to " + std::to_string(hi);
    if (!v.is_number_integer() || (v.is_number_integer() && !v.is_number_unsigned() && v.get<std::int64_t>() < 0)) {
        return Error::invalidParams(field, range, v.dump(), "config " + field + " must be " + range);
    }
    const auto n = v.get<std::uint64_t>();
    if (n < lo || n > hi) {
        return Error::invalidParams(field, range, v.dump(), "config " + field + " must be " + range);
    }
    out = static_cast<T>(n);
    return ok();
}

}  // namespace

Status parseListen(const std::string& text, const std::string& field, std::string& host,
                   std::uint16_t& port) {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos || colon + 1 >= text.size()) {
        return Error::invalidParams(field, "HOST:PORT, e.g. 127.0.0.1:7287", text);
    }
    std::string h = text.substr(0, colon);
    if (h.size() >= 2 && h.front() == '[' && h.back() == ']') h = h.substr(1, h.size() - 2);
    const std::string p = text.substr(colon + 1);
    if (h.empty() || p.find_first_not_of("0123456789") != std::string::npos || p.size() > 5 ||
        std::stoul(p) > 65535) {
        return Error::invalidParams(field, "HOST:PORT with a port from 0 to 65535", text);
    }
    host = h;
    port = static_cast<std::uint16_t>(std::stoul(p));
    return ok();
}

Expected<DaemonConfig> parseConfig(const std::string& text, const std::string& origin) {
    Json doc = Json::parse(text, nullptr, false, /*ignore_comments=*/true);
    if (doc.is_discarded() || !doc.is_object()) {
        return Error::invalidParams("config", "a JSON object", origin,
                                    "config " + origin + " is not a valid JSON object");
    }
    CUP_TRY(onlyKnownKeys(doc, "",
                          {"listen", "unix_socket", "data_dir", "log_level", "access", "jobs",
                           "limits", "sim", "devices", "source", "cup", "simulator", "$comment"}));
    DaemonConfig c;
    c.path = origin;
    c.effective = doc;
    if (doc.contains("listen")) {
        CUP_TRY(expectType(doc["listen"], "listen", Json::value_t::string, "\"HOST:PORT\""));
        CUP_TRY(parseListen(doc["listen"].get<std::string>(), "listen", c.listenHost,
                            c.listenPort));
    }
    if (doc.contains("unix_socket")) {
        CUP_TRY(expectType(doc["unix_socket"], "unix_socket", Json::value_t::string, "a path"));
        c.unixSocket = doc["unix_socket"].get<std::string>();
    }
    if (doc.contains("data_dir")) {
        CUP_TRY(expectType(doc["data_dir"], "data_dir", Json::value_t::string, "a folder path"));
        c.dataDir = doc["data_dir"].get<std::string>();
    }
    if (doc.contains("log_level")) {
        const std::set<std::string> levels{"trace", "debug", "info", "warn", "error", "critical",
                                           "off"};
        if (!doc["log_level"].is_string() || levels.count(doc["log_level"]) == 0) {
            return Error::invalidParams("log_level",
                                        "one of trace, debug, info, warn, error, critical, off",
                                        doc["log_level"].dump());
        }
        c.logLevel = doc["log_level"].get<std::string>();
    }
    if (doc.contains("access")) {
        const Json& a = doc["access"];
        CUP_TRY(expectType(a, "access", Json::value_t::object, "an object"));
        CUP_TRY(onlyKnownKeys(a, "access", {"trusted", "token_file", "unix_role"}));
        if (a.contains("trusted")) {
            CUP_TRY(expectType(a["trusted"], "access.trusted", Json::value_t::array,
                               "a list of CIDR networks"));
            c.trusted.clear();
            for (std::size_t k = 0; k < a["trusted"].size(); ++k) {
                const std::string field = "access.trusted[" + std::to_string(k) + "]";
                CUP_TRY(expectType(a["trusted"][k], field, Json::value_t::string,
                                   "a CIDR network like \"127.0.0.0/8\""));
                c.trusted.push_back(a["trusted"][k].get<std::string>());
            }
        }
        if (a.contains("token_file")) {
            CUP_TRY(expectType(a["token_file"], "access.token_file", Json::value_t::string,
                               "a path"));
            c.tokenFile = a["token_file"].get<std::string>();
        }
        if (a.contains("unix_role")) {
            if (!a["unix_role"].is_string() ||
                (a["unix_role"] != "operator" && a["unix_role"] != "admin")) {
                return Error::invalidParams("access.unix_role", "\"operator\" or \"admin\"",
                                            a["unix_role"].dump());
            }
            c.unixRole = a["unix_role"].get<std::string>();
        }
    }
    if (doc.contains("jobs")) {
        const Json& j = doc["jobs"];
        CUP_TRY(expectType(j, "jobs", Json::value_t::object, "an object"));
        CUP_TRY(onlyKnownKeys(j, "jobs", {"queue", "max_queue"}));
        if (j.contains("queue")) {
            CUP_TRY(expectType(j["queue"], "jobs.queue", Json::value_t::boolean, "true or false"));
            c.queueJobs = j["queue"].get<bool>();
        }
        if (j.contains("max_queue")) {
            CUP_TRY(expectType(j["max_queue"], "jobs.max_queue", Json::value_t::number_unsigned,
                               "a whole number ≥ 0"));
            c.maxQueue = j["max_queue"].get<std::size_t>();
        }
    }
    if (doc.contains("limits")) {
        const Json& l = doc["limits"];
        CUP_TRY(expectType(l, "limits", Json::value_t::object, "an object"));
        CUP_TRY(onlyKnownKeys(l, "limits", {"line_bytes", "event_queue", "max_iterations", "heartbeat_ms",
                                             "max_connections", "line_timeout_ms", "idle_timeout_ms",
                                             "socket_send_buffer_bytes", "max_sweep_points",
                                             "disk_reserve_bytes", "max_batch", "max_subscriptions",
                                             "job_history_bytes", "shot_index_bytes"}));
        // Every limit has a range: a typo of 0 or of three extra digits must not turn a limit
        // off or make it meaningless.
        // Up to an exabyte: a reserve larger than any disk is how a test (or a read-only lab) says
        // "no sweeps here".
        CUP_TRY(readLimit(l, "disk_reserve_bytes", 0, 1ull << 60, c.diskReserveBytes));
        CUP_TRY(readLimit(l, "max_sweep_points", 1, 1000000, c.maxSweepPoints));
        CUP_TRY(readLimit(l, "socket_send_buffer_bytes", 0, 1ull << 30, c.socketSendBuffer));
        std::uint64_t heartbeatMs = static_cast<std::uint64_t>(c.heartbeatInterval.count());
        CUP_TRY(readLimit(l, "heartbeat_ms", 100, 3600000, heartbeatMs));
        c.heartbeatInterval = std::chrono::milliseconds(heartbeatMs);
        CUP_TRY(readLimit(l, "line_bytes", 1024, 1ull << 30, c.lineLimitBytes));
        CUP_TRY(readLimit(l, "event_queue", 1, 1000000, c.eventQueue));
        CUP_TRY(readLimit(l, "max_iterations", 1, 100000, c.maxIterations));
        CUP_TRY(readLimit(l, "max_connections", 1, 100000, c.maxConnections));
        std::uint64_t lineTimeoutMs = static_cast<std::uint64_t>(c.lineTimeout.count());
        CUP_TRY(readLimit(l, "line_timeout_ms", 10, 3600000, lineTimeoutMs));
        c.lineTimeout = std::chrono::milliseconds(lineTimeoutMs);
        // 0: observers are never idle-closed (e.g. a console that only watches events).
        std::uint64_t idleTimeoutMs = static_cast<std::uint64_t>(c.idleTimeout.count());
        CUP_TRY(readLimit(l, "idle_timeout_ms", 0, 86400000, idleTimeoutMs));
        c.idleTimeout = std::chrono::milliseconds(idleTimeoutMs);
        CUP_TRY(readLimit(l, "max_batch", 1, 100000, c.maxBatch));
        CUP_TRY(readLimit(l, "max_subscriptions", 1, 4096, c.maxSubscriptions));
        CUP_TRY(readLimit(l, "job_history_bytes", 1024, 1ull << 32, c.jobHistoryBytes));
        CUP_TRY(readLimit(l, "shot_index_bytes", 1024, 1ull << 36, c.shotIndexBytes));
    }
    if (doc.contains("sim")) {
        CUP_TRY(expectType(doc["sim"], "sim", Json::value_t::object, "an object"));
        c.sim = doc["sim"];
        // The daemon's own key inside sim; the rest is the simulated lab's (sim/lab.h).
        if (c.sim.contains("calibrate_at_start")) {
            CUP_TRY(expectType(c.sim["calibrate_at_start"], "sim.calibrate_at_start",
                               Json::value_t::boolean, "true or false"));
            c.calibrateAtStart = c.sim["calibrate_at_start"].get<bool>();
            c.sim.erase("calibrate_at_start");
        }
    }
    if (doc.contains("devices")) {
        CUP_TRY(expectType(doc["devices"], "devices", Json::value_t::object, "an object"));
        c.devices = doc["devices"];
    }
    if (doc.contains("cup")) {
        CUP_TRY(expectType(doc["cup"], "cup", Json::value_t::object, "an object"));
        c.cup = doc["cup"];
    }
    // `simulator` belongs to cupd-sim (the world behind config/lab-sim.json): the daemon reaches
    // that lab only through its devices, so it reads nothing there.
    if (doc.contains("simulator") && !doc.contains("devices")) {
        return Error::invalidParams("devices", "a devices block beside simulator",
                                    std::string("missing"),
                                    "this config has a simulator block (cupd-sim's) but no "
                                    "devices block: the daemon would reach no instrument");
    }
    if (doc.contains("source")) {
        CUP_TRY(expectType(doc["source"], "source", Json::value_t::object, "an object"));
        c.source = doc["source"];
    }
    return c;
}

Expected<DaemonConfig> loadConfigFile(const std::string& path) {
    std::ifstream in(path);
    if (!in) {
        return Error::invalidParams("--config", "a readable JSON file", path,
                                    "cannot read config file '" + path + "'");
    }
    std::stringstream text;
    text << in.rdbuf();
    return parseConfig(text.str(), path);
}

Expected<DaemonConfig> embeddedConfig() { return parseConfig(kEmbeddedSimConfig, "embedded"); }

}  // namespace cup::daemon

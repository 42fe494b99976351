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
        CUP_TRY(onlyKnownKeys(a, "access", {"trusted", "token_file"}));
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
                                             "socket_send_buffer_bytes", "max_sweep_points",
                                             "disk_reserve_bytes"}));
        if (l.contains("disk_reserve_bytes")) {
            CUP_TRY(expectType(l["disk_reserve_bytes"], "limits.disk_reserve_bytes",
                               Json::value_t::number_unsigned, "a whole number of bytes ≥ 0"));
            c.diskReserveBytes = l["disk_reserve_bytes"].get<std::uint64_t>();
        }
        if (l.contains("max_sweep_points")) {
            CUP_TRY(expectType(l["max_sweep_points"], "limits.max_sweep_points",
                               Json::value_t::number_unsigned, "a whole number ≥ 1"));
            c.maxSweepPoints = std::max<std::size_t>(1, l["max_sweep_points"].get<std::size_t>());
        }
        if (l.contains("socket_send_buffer_bytes")) {
            CUP_TRY(expectType(l["socket_send_buffer_bytes"], "limits.socket_send_buffer_bytes",
                               Json::value_t::number_unsigned, "a whole number of bytes (0: the kernel's)"));
            c.socketSendBuffer = l["socket_send_buffer_bytes"].get<std::size_t>();
        }
        if (l.contains("heartbeat_ms")) {
            CUP_TRY(expectType(l["heartbeat_ms"], "limits.heartbeat_ms",
                               Json::value_t::number_unsigned, "a whole number of ms ≥ 100"));
            c.heartbeatInterval = std::chrono::milliseconds(
                std::max<std::int64_t>(100, l["heartbeat_ms"].get<std::int64_t>()));
        }
        if (l.contains("line_bytes")) {
            CUP_TRY(expectType(l["line_bytes"], "limits.line_bytes",
                               Json::value_t::number_unsigned, "a whole number of bytes"));
            c.lineLimitBytes = l["line_bytes"].get<std::size_t>();
            if (c.lineLimitBytes < 1024) {
                return Error::invalidParams("limits.line_bytes", "at least 1024",
                                            static_cast<std::int64_t>(c.lineLimitBytes));
            }
        }
        if (l.contains("event_queue")) {
            CUP_TRY(expectType(l["event_queue"], "limits.event_queue",
                               Json::value_t::number_unsigned, "a whole number ≥ 1"));
            c.eventQueue = std::max<std::size_t>(1, l["event_queue"].get<std::size_t>());
        }
        if (l.contains("max_iterations")) {
            CUP_TRY(expectType(l["max_iterations"], "limits.max_iterations",
                               Json::value_t::number_unsigned, "a whole number ≥ 1"));
            c.maxIterations = l["max_iterations"].get<int>();
        }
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

#pragma once
// cupd's configuration: JSON, validated at start with messages that name the key and say what
// is expected; unknown keys are errors (a typo must not silently fall back to a default).
// Value type.

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

namespace cup::daemon {

struct DaemonConfig {
    std::string listenHost = "127.0.0.1";
    std::uint16_t listenPort = 7287;
    std::string unixSocket;  // empty: none
    std::string dataDir = "data";
    std::string logLevel = "info";
    std::vector<std::string> trusted = {"127.0.0.0/8", "::1/128"};
    std::string tokenFile;  // empty: auth.login always fails
    std::string unixRole = "operator";  // access.unix_role: "operator" or "admin"
    bool queueJobs = false;
    std::size_t maxQueue = 4;
    std::size_t lineLimitBytes = 16u * 1024u * 1024u;
    std::size_t eventQueue = 1024;
    std::size_t socketSendBuffer = 256u * 1024u;  // limits.socket_send_buffer_bytes
    int maxIterations = 10000;
    std::size_t maxSweepPoints = 1000;  // limits.max_sweep_points
    // limits.disk_reserve_bytes: what a sweep must leave free on the data dir's file system, so
    // that a long sweep cannot fill the disk the system (and the daemon's own log) live on.
    std::uint64_t diskReserveBytes = 512ull * 1024 * 1024;
    std::size_t maxBatch = 100;            // limits.max_batch: elements of one JSON-RPC batch
    std::size_t maxSubscriptions = 64;     // limits.max_subscriptions: topics per connection
    std::size_t jobHistoryBytes = 8u << 20;  // limits.job_history_bytes: ended jobs kept for jobs.get
    std::size_t shotIndexBytes = 64u << 20;  // limits.shot_index_bytes: shot summaries kept in memory
    std::size_t maxConnections = 64;                 // limits.max_connections
    std::chrono::milliseconds lineTimeout{30000};    // limits.line_timeout_ms: a partial line
    std::chrono::milliseconds idleTimeout{300000};   // limits.idle_timeout_ms: observers; 0 never
    bool calibrateAtStart = true;  // sim.calibrate_at_start: the simulated lab only
    std::chrono::milliseconds heartbeatInterval{5000};  // limits.heartbeat_ms
    nlohmann::json sim;      // the simulated lab, when present (null otherwise)
    nlohmann::json devices;  // real instruments (lab config)
    nlohmann::json source;   // light-spring source defaults
    nlohmann::json cup;      // lab geometry: frames, height, width, shear_px_per_frame, mask_*
    nlohmann::json effective;  // the whole document as loaded, for shot files
    std::string path;          // where it came from ("embedded" for the default)
};

// Parses and validates a JSON document.
Expected<DaemonConfig> parseConfig(const std::string& text, const std::string& origin);
Expected<DaemonConfig> loadConfigFile(const std::string& path);
// The embedded default: config/sim.json compiled in.
Expected<DaemonConfig> embeddedConfig();

// "HOST:PORT" (IPv6 as "[::1]:7287"); the error names `field`.
Status parseListen(const std::string& text, const std::string& field, std::string& host,
                   std::uint16_t& port);

}  // namespace cup::daemon

#pragma once
// Runs the real cupd binary for an integration test: a temporary data dir and config, a free
// loopback port (cupd binds port 0 and prints the port it got), stopped with SIGTERM at the end
// (SIGKILL if it does not exit within its deadline).

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace cup::test {

class DaemonProcess {
public:
    // `configOverrides` is merged (RFC 7386) over the embedded default (config/sim.json, with
    // sim.calibrate_at_start false) and written to a temporary config file; `extraArgs` are
    // added to cupd's command line.
    explicit DaemonProcess(nlohmann::json configOverrides = nlohmann::json::object(),
                           std::vector<std::string> extraArgs = {});
    ~DaemonProcess();
    DaemonProcess(const DaemonProcess&) = delete;
    DaemonProcess& operator=(const DaemonProcess&) = delete;

    // Starts cupd and waits (bounded) for its "listening" line. False when it exited instead;
    // output() then says why.
    bool start(std::chrono::milliseconds timeout = std::chrono::milliseconds(20000));
    // SIGTERM and wait; returns the exit status (or −1 when it had to be killed).
    int stop(std::chrono::milliseconds timeout = std::chrono::milliseconds(10000));
    void kill9();
    // Waits for the process to exit by itself (e.g. after system.shutdown).
    int waitExit(std::chrono::milliseconds timeout);

    std::uint16_t port() const { return port_; }
    pid_t pid() const { return pid_; }
    // The exit status when start() found that cupd had exited (−1 before or otherwise).
    int exitStatus() const { return exitStatus_; }
    const std::string& dataDir() const { return dataDir_; }
    // Before start(): use another daemon's data dir (tests of what two daemons there do).
    void useDataDir(std::string dir) { dataDir_ = std::move(dir); }
    // Before start(): cupd runs with at most this many open files (RLIMIT_NOFILE).
    void limitOpenFiles(unsigned count) { openFileLimit_ = count; }
    const std::string& configPath() const { return configPath_; }
    const std::string& workDir() const { return workDir_; }
    std::string output();  // what cupd printed so far (stdout and stderr)
    bool running() const { return pid_ > 0; }

private:
    void readAvailable(int timeoutMs);

    nlohmann::json config_;
    std::vector<std::string> extraArgs_;
    std::string workDir_;
    std::string dataDir_;
    std::string configPath_;
    pid_t pid_ = -1;
    int exitStatus_ = -1;
    unsigned openFileLimit_ = 0;  // 0: inherited
    int outFd_ = -1;
    std::string output_;
    std::uint16_t port_ = 0;
};

// A folder under /tmp removed with its contents when the object dies.
class TempDir {
public:
    TempDir();
    ~TempDir();
    const std::string& path() const { return path_; }

private:
    std::string path_;
};

}  // namespace cup::test

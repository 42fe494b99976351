// cupd: parse the command line, load the config, run the daemon until SIGINT/SIGTERM or
// system.shutdown.
#include <malloc.h>

#include <csignal>
#include <cstdio>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cup/daemon/app.h>

namespace {

int badInput(const cup::Error& e) {
    std::fprintf(stderr, "cupd: %s\n", e.describe().c_str());
    return 2;
}

// A value that is wrong (config, path, address) is bad input; anything else that stops the start
// (another cupd holds the data dir, a disk error) is a failure.
int startFailed(const cup::Error& e) {
    if (e.code == cup::ErrorCode::kInvalidParams) return badInput(e);
    std::fprintf(stderr, "cupd: %s\n", e.describe().c_str());
    return 1;
}

}  // namespace

int main(int argc, char** argv) {
    // A shot allocates and frees cube-sized buffers (8 MiB for 32 x 256 x 256 floats) on the job
    // thread and the readers. glibc raises its mmap threshold after the first such free and then
    // keeps every later one in its heap, which never shrinks: scripts/soak saw RSS climb by a
    // cube per few shots (67 -> 327 MiB in 3 minutes). A fixed threshold gives them back.
    mallopt(M_MMAP_THRESHOLD, 1 << 20);
    CLI::App cli{"cupd: acquisition, control and reconstruction daemon for the CUP lab"};
    std::string configPath, listen, unixPath, dataDir, logLevel;
    cli.add_option("--config", configPath, "config file (default: the embedded simulated lab)");
    cli.add_option("--listen", listen, "TCP HOST:PORT (overrides the config)");
    cli.add_option("--unix", unixPath, "Unix socket path (overrides the config)");
    cli.add_option("--data-dir", dataDir, "where shots and sweeps are stored");
    cli.add_option("--log-level", logLevel, "trace|debug|info|warn|error");
    CLI11_PARSE(cli, argc, argv);

    auto config = configPath.empty() ? cup::daemon::embeddedConfig()
                                     : cup::daemon::loadConfigFile(configPath);
    if (!config) return badInput(config.error());
    if (!listen.empty()) {
        if (auto s = cup::daemon::parseListen(listen, "--listen", config->listenHost,
                                              config->listenPort);
            !s) {
            return badInput(s.error());
        }
    }
    if (!unixPath.empty()) config->unixSocket = unixPath;
    if (!dataDir.empty()) config->dataDir = dataDir;
    if (!logLevel.empty()) config->logLevel = logLevel;
    spdlog::set_level(spdlog::level::from_str(config->logLevel));

    // Signals are taken synchronously by one thread, so the rest of the daemon never runs in a
    // signal handler.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    cup::daemon::App app(std::move(*config));
    if (auto started = app.start(); !started) return startFailed(started.error());
    std::printf("cupd listening on %s:%u — try: build/bin/cupctl --connect %s:%u call system.info\n",
                app.config().listenHost.c_str(), app.tcpPort(), app.config().listenHost.c_str(),
                app.tcpPort());
    std::fflush(stdout);

    std::thread signalWaiter([&app, signals] {
        int received = 0;
        sigwait(&signals, &received);
        spdlog::info("signal {} received; shutting down", received);
        app.requestShutdown();
    });
    app.waitForShutdown();
    app.stop();
    // If the shutdown came from system.shutdown, wake the signal thread so it can be joined.
    pthread_kill(signalWaiter.native_handle(), SIGTERM);
    signalWaiter.join();
    spdlog::info("cupd stopped");
    return 0;
}

// cupd-sim: the whole simulated lab as its own process, so that cupd with a lab config pointed
// at loopback runs exactly as in the lab.
//   build/bin/cupd-sim --config config/lab-sim.json [--camera-address 127.0.0.N]
// Exit status: 0 stopped by SIGINT/SIGTERM, 1 could not start (a port taken: the message names
// it), 2 bad input.

#include <signal.h>

#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cup/sim/lab.h>

#include "cupd_sim_config.h"

namespace {

using namespace cup;

void printEndpoints(const sim::SimLab& lab, const sim::SimLabConfig& config) {
    std::printf(
        "camera  GigE Vision (Aravis fake camera)  %s:3956  sensor %zux%zu, trigger %g Hz\n",
        lab.cameraAddress().c_str(), lab.sensorHeight(), lab.sensorWidth(),
        config.cameraTriggerFrequency);
    std::printf("stage   Modbus TCP                       %s:%d\n", config.stageHost.c_str(),
                lab.stagePort());
    std::printf("streak  RemoteEx                         %s:%u (data %u)\n",
                config.streakHost.c_str(), unsigned{lab.streakPort()},
                unsigned{lab.streakDataPort()});
    std::printf("dmd     DLPC900 over hid-tcp             %s:%u\n", config.dmdHost.c_str(),
                unsigned{lab.dmdPort()});
    std::printf("cupd-sim: ready (SIGINT or SIGTERM stops it)\n");
    std::fflush(stdout);
}

int run(const sim::tool::CupdSimOptions& options) {
    auto setup = sim::tool::loadCupdSimSetup(options);
    if (!setup) {
        std::fprintf(stderr, "cupd-sim: %s\n", setup.error().describe().c_str());
        return 2;
    }
    spdlog::set_level(spdlog::level::from_str(setup->logLevel));

    // Blocked before any thread starts, so that every server thread inherits the mask and only
    // the sigwait below ever sees them.
    sigset_t stopSignals;
    sigemptyset(&stopSignals);
    sigaddset(&stopSignals, SIGINT);
    sigaddset(&stopSignals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stopSignals, nullptr);
    ::signal(SIGPIPE, SIG_IGN);  // a client that vanishes mid-reply must not stop the lab

    auto lab = sim::SimLab::start(setup->lab);
    if (!lab) {
        std::fprintf(stderr, "cupd-sim: cannot start the simulated lab: %s\n",
                     lab.error().message.c_str());
        return 1;
    }
    printEndpoints(**lab, setup->lab);

    int received = 0;
    sigwait(&stopSignals, &received);
    spdlog::info("cupd-sim: {} received, stopping", received == SIGINT ? "SIGINT" : "SIGTERM");
    lab->reset();  // every server stops and joins its thread
    std::printf("cupd-sim: stopped\n");
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    spdlog::set_default_logger(spdlog::stderr_color_mt("cupd-sim"));
    sim::tool::CupdSimOptions options;
    CLI::App app{"cupd-sim: the simulated CUP lab (camera, stage, streak unit, DMD) on loopback"};
    app.add_option("--config", options.configPath,
                   "daemon config whose devices block says where each device listens "
                   "(config/lab-sim.json)")
        ->required();
    std::string cameraAddress;
    app.add_option("--camera-address", cameraAddress,
                   "serve the camera at this address instead of devices.camera.address "
                   "(an address an interface has)");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;
    }
    if (!cameraAddress.empty()) options.cameraAddress = cameraAddress;
    try {
        return run(options);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "cupd-sim: %s\n", e.what());
        return 1;
    }
}

// cupctl: the operator's command line for cupd. `theory` works locally; the rest talk to the
// daemon over its socket API (../shared/design/API.md).
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "session.h"

int main(int argc, char** argv) {
    try {
        CLI::App app{"cupctl: talk to cupd, and compute light-spring theory locally"};
        app.require_subcommand(1);
        app.footer(cup::cupctl::exitStatusHelp());
        int exitCode = cup::cupctl::kExitOk;
        auto target = std::make_shared<cup::cupctl::Target>();
        app.add_option("--connect", target->connect, "cupd's HOST:PORT (default 127.0.0.1:7287)");
        app.add_option("--unix", target->unixPath, "cupd's Unix socket");
        app.add_option("--timeout", target->timeoutS,
                       "seconds to wait for each answer (default 30; shot, calibrate, save 600)")
            ->check(CLI::PositiveNumber);
        app.add_option("--token-file", target->tokenFile,
                       "log in with this token first (auth.login), when not on a trusted network");
        cup::cupctl::addTheoryCommand(app, &exitCode);
        cup::cupctl::addDaemonCommands(app, target, &exitCode);
        cup::cupctl::addShotCommands(app, target, &exitCode);
        cup::cupctl::addInstrumentCommands(app, target, &exitCode);
        cup::cupctl::addSweepCommands(app, target, &exitCode);
        // Whatever a command throws ends here as exit 1 with a message.
        return cup::cupctl::runCommandLine(app, argc, argv, exitCode);
    } catch (const std::exception& e) {  // while setting up the command line
        std::cerr << "cupctl: unexpected failure: " << e.what() << "\n";
    } catch (...) {
        std::cerr << "cupctl: unexpected failure of an unknown kind\n";
    }
    return cup::cupctl::kExitFailure;
}

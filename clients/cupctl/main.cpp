// cupctl: the operator's command line for cupd. `theory` works locally; the rest talk to the
// daemon over its socket API (../shared/design/API.md).
#include <CLI/CLI.hpp>

#include "commands.h"
#include "session.h"

int main(int argc, char** argv) {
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
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int status = app.exit(e);
        return status == 0 ? 0 : cup::cupctl::kExitBadInput;
    }
    return exitCode;
}

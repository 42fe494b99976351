// cup-bench: reconstruction benchmarks that print one JSON object (or a line for people).
#include <CLI/CLI.hpp>

#include "commands.h"

int main(int argc, char** argv) {
    CLI::App app{"cup-bench: cupd's reconstruction benchmarks"};
    app.require_subcommand(1);
    int exitCode = cup::bench::kExitOk;
    cup::bench::addSciCommand(app, &exitCode);
    cup::bench::addCupCommand(app, &exitCode);
    cup::bench::addLightSpringCommand(app, &exitCode);
    cup::bench::addLightSpringMatrixCommand(app, &exitCode);
    cup::bench::addPullsCommand(app, &exitCode);
    cup::bench::addEffectsCommand(app, &exitCode);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int status = app.exit(e);
        return status == 0 ? 0 : cup::bench::kExitBadInput;
    }
    return exitCode;
}

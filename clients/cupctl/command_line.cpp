#include <exception>
#include <iostream>
#include <string>

#include "commands.h"

namespace cup::cupctl {

namespace {

// `cupctl shot: what`, naming the command that was running when it can.
int reportUnexpected(const CLI::App& app, const std::string& what) {
    std::string command;
    try {
        for (const CLI::App* sub : app.get_subcommands()) command += " " + sub->get_name();
    } catch (...) {  // the name is a nicety
    }
    std::cerr << "cupctl" << command << ": " << what
              << "\n  what to do: this is a cupctl bug or a reply it did not expect; report it "
                 "with the command line\n"
              << std::flush;
    return kExitFailure;
}

}  // namespace

int runCommandLine(CLI::App& app, int argc, char** argv, const int& exitCode) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int status = app.exit(e);
        return status == 0 ? kExitOk : kExitBadInput;
    } catch (const std::exception& e) {
        return reportUnexpected(app, std::string("unexpected failure: ") + e.what());
    } catch (...) {
        return reportUnexpected(app, "unexpected failure of an unknown kind");
    }
    return exitCode;
}

}  // namespace cup::cupctl

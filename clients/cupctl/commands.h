#pragma once
// cupctl's subcommands; each file registers its own group on the CLI11 app.

#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

namespace cup::cupctl {

// Exit status by class of failure, so that scripts can branch without parsing messages. The
// help footer (exitStatusHelp) and the README list them; keep the three in step.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;       // cupd failed inside (-32603), or a local failure
inline constexpr int kExitBadInput = 2;      // usage, -32700, -32600, -32601, -32602, -32008
inline constexpr int kExitUnreachable = 3;   // no connection to cupd, or it was lost
inline constexpr int kExitDevice = 4;        // -32001 device_unavailable, -32002 device_fault
inline constexpr int kExitBenchTaken = 5;    // -32003 busy, -32050 locked
inline constexpr int kExitNotFound = 6;      // -32004
inline constexpr int kExitUnauthorized = 7;  // -32005
inline constexpr int kExitTimeout = 8;       // -32006, or no answer within --timeout
inline constexpr int kExitInvalidState = 9;  // -32007
inline constexpr int kExitAborted = 10;      // -32009

// Where the daemon is and how to talk to it: the global options.
struct Target {
    std::string connect;             // HOST:PORT, default 127.0.0.1:7287
    std::string unixPath;            // instead of TCP
    std::optional<double> timeoutS;  // --timeout: overrides each command's own wait
    std::string tokenFile;           // --token-file: auth.login first, for untrusted peers
};

void addTheoryCommand(CLI::App& app, int* exitCode);
void addDaemonCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode);
void addShotCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode);
void addInstrumentCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode);
void addSweepCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode);

// Parses the command line, which runs the command chosen (its callback sets `exitCode`), and
// returns the exit status: a usage error is kExitBadInput; anything a command throws, of any
// type (a reply shaped as no one expected, memory), is a message on stderr and kExitFailure,
// never an abort.
int runCommandLine(CLI::App& app, int argc, char** argv, const int& exitCode);

}  // namespace cup::cupctl

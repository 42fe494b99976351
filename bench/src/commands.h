#pragma once
// The cup-bench subcommands; each file registers its own.

#include <CLI/CLI.hpp>

namespace cup::bench {

// Exit statuses of the tools: 0 ok, 1 failure while running, 2 bad input (a message says what).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;

// Each adds its subcommand to `app` and sets `*exitCode` when it runs.
void addSciCommand(CLI::App& app, int* exitCode);
void addCupCommand(CLI::App& app, int* exitCode);
void addLightSpringCommand(CLI::App& app, int* exitCode);
void addLightSpringMatrixCommand(CLI::App& app, int* exitCode);
void addPullsCommand(CLI::App& app, int* exitCode);
void addEffectsCommand(CLI::App& app, int* exitCode);

}  // namespace cup::bench

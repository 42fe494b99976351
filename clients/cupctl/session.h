#pragma once
// The RPC plumbing that every daemon command shares: one connection per command (logged in
// when --token-file is given), calls bounded by the command's wait or --timeout, and the one
// way a failure becomes a message on stderr and an exit status. Thread-bound, like RpcClient.

#include <chrono>
#include <functional>
#include <string>

#include <cup/client/rpc_client.h>
#include <cup/core/expected.h>

#include "commands.h"

namespace cup::cupctl {

using client::Json;
using Seconds = std::chrono::duration<double>;

// How long a command waits for an answer unless --timeout says otherwise.
inline constexpr Seconds kQuickWait{30};
inline constexpr Seconds kLongWait{600};  // shots and calibrations

class Session {
public:
    static Expected<Session> open(const Target& target);

    // Calls `method`; events that arrive meanwhile go to `onEvent` (if set) as they come.
    Expected<Json> call(const std::string& method, Json params = Json::object(),
                        Seconds wait = kQuickWait, const client::EventHandler& onEvent = {});
    // The next event of a subscription, waiting at most `wait`.
    Expected<Json> nextEvent(Seconds wait);

private:
    Session(client::RpcClient client, const Target& target)
        : client_(std::move(client)), timeoutS_(target.timeoutS) {}
    client::Milliseconds deadline(Seconds wait) const;

    client::RpcClient client_;
    std::optional<double> timeoutS_;
};

// Opens a session and runs `body`; a failure anywhere is reported as `cupctl COMMAND: …` and
// turned into its exit status.
int runWithSession(const Target& target, const std::string& command,
                   const std::function<Status(Session&)>& body);

// A failure of cupctl itself (bad option combination, unwritable file, a reply it cannot use):
// reported without the daemon's side of the story. `code` picks the exit status.
Error localError(ErrorCode code, std::string message);

// Prints what went wrong, what to do, and cupd's own message and data; returns the exit status.
int report(const std::string& command, const Error& error);
int exitStatusFor(const Error& error);
// The exit-status table for `cupctl --help`.
std::string exitStatusHelp();

}  // namespace cup::cupctl

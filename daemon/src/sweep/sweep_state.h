#pragma once
// The sweep state machine of API.md: running ⇄ paused, running → interrupted (the daemon went
// away mid-sweep) → running on resume, and the ends done / aborted / failed. Requests from
// clients (pause, resume, stop, abort) either act now (a sweep with no job running) or are
// left for the running job to honour between points or by cancelling the current shot.
// Anything else is −32007 naming the state. Pure functions; thread-safe.

#include <optional>
#include <string>

#include <cup/core/expected.h>

namespace cup::daemon::sweep {

enum class SweepState { kRunning, kPaused, kInterrupted, kDone, kAborted, kFailed };
enum class SweepRequest { kPause, kResume, kStop, kAbort };

const char* toString(SweepState state);
const char* toString(SweepRequest request);
std::optional<SweepState> stateFromString(const std::string& name);
std::optional<SweepRequest> requestFromString(const std::string& name);
bool isFinal(SweepState state);

struct Decision {
    enum class Kind {
        kNow,      // the sweep is in `next` at once (no job runs)
        kPending,  // the running job honours it: `pending` is what it will do
        kStartRun  // a new job continues the sweep at its first point not done
    };
    Kind kind = Kind::kNow;
    SweepState next = SweepState::kRunning;
    SweepRequest pending = SweepRequest::kStop;
    bool cancelPoint = false;  // the current point's shot is cancelled (pause, abort)
};

// What `request` does to a sweep in `state` with `pending` already asked of its running job.
Expected<Decision> decide(SweepState state, std::optional<SweepRequest> pending,
                          SweepRequest request, const std::string& sweepId);

// The state a run ends in when no point failed it, from what was asked of it and whether
// every point is done (the table in sweep_state.cpp).
SweepState settle(std::optional<SweepRequest> pending, bool finished);

// What a record read at start-up is in: a sweep that was running when the daemon went away is
// interrupted; every other state holds.
SweepState afterRestart(SweepState recorded);

}  // namespace cup::daemon::sweep

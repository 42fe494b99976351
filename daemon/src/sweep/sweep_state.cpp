#include "sweep_state.h"

namespace cup::daemon::sweep {

namespace {

Error invalidState(SweepState state, std::optional<SweepRequest> pending, SweepRequest request,
                   const std::string& sweepId, const std::string& why) {
    std::string described = toString(state);
    if (pending) described += std::string(" (") + toString(*pending) + " requested)";
    Error e{ErrorCode::kInvalidState,
            std::string("cannot ") + toString(request) + " sweep " + sweepId + ": it is " +
                described + "; " + why,
            {}};
    e.data["state"] = std::string(toString(state));
    e.data["sweep_id"] = sweepId;
    e.data["request"] = std::string(toString(request));
    if (pending) e.data["pending"] = std::string(toString(*pending));
    return e;
}

}  // namespace

const char* toString(SweepState state) {
    switch (state) {
        case SweepState::kRunning: return "running";
        case SweepState::kPaused: return "paused";
        case SweepState::kInterrupted: return "interrupted";
        case SweepState::kDone: return "done";
        case SweepState::kAborted: return "aborted";
        case SweepState::kFailed: return "failed";
    }
    return "failed";
}

const char* toString(SweepRequest request) {
    switch (request) {
        case SweepRequest::kPause: return "pause";
        case SweepRequest::kResume: return "resume";
        case SweepRequest::kStop: return "stop";
        case SweepRequest::kAbort: return "abort";
    }
    return "stop";
}

std::optional<SweepState> stateFromString(const std::string& name) {
    for (SweepState s : {SweepState::kRunning, SweepState::kPaused, SweepState::kInterrupted,
                         SweepState::kDone, SweepState::kAborted, SweepState::kFailed}) {
        if (name == toString(s)) return s;
    }
    return std::nullopt;
}

std::optional<SweepRequest> requestFromString(const std::string& name) {
    for (SweepRequest r : {SweepRequest::kPause, SweepRequest::kResume, SweepRequest::kStop,
                           SweepRequest::kAbort}) {
        if (name == toString(r)) return r;
    }
    return std::nullopt;
}

bool isFinal(SweepState state) {
    return state == SweepState::kDone || state == SweepState::kAborted || state == SweepState::kFailed;
}

Expected<Decision> decide(SweepState state, std::optional<SweepRequest> pending,
                          SweepRequest request, const std::string& sweepId) {
    if (isFinal(state)) {
        return invalidState(state, pending, request, sweepId,
                            "it has ended (start a new sweep with sweep.start)");
    }
    Decision d;
    if (state == SweepState::kRunning) {
        if (request == SweepRequest::kResume) {
            return invalidState(state, pending, request, sweepId, "only a paused or interrupted sweep resumes");
        }
        if (pending) {
            // A stop waits for its point to finish; an abort may still cut that short. A pause or
            // an abort already cancels within one solver iteration: nothing more to ask.
            if (*pending == SweepRequest::kStop && request == SweepRequest::kAbort) {
                d.kind = Decision::Kind::kPending;
                d.pending = SweepRequest::kAbort;
                d.cancelPoint = true;
                return d;
            }
            return invalidState(state, pending, request, sweepId, "wait until that has taken effect");
        }
        d.kind = Decision::Kind::kPending;
        d.pending = request;
        d.cancelPoint = request != SweepRequest::kStop;  // stop finishes the current point
        return d;
    }
    // paused or interrupted: no job runs.
    switch (request) {
        case SweepRequest::kPause:
            return invalidState(state, pending, request, sweepId, "only a running sweep pauses");
        case SweepRequest::kResume:
            d.kind = Decision::Kind::kStartRun;
            d.next = SweepState::kRunning;
            return d;
        case SweepRequest::kStop:
            d.next = SweepState::kDone;  // nothing is being measured: it ends where it is
            return d;
        case SweepRequest::kAbort:
            d.next = SweepState::kAborted;
            return d;
    }
    return d;
}

// finished  pending  → state
// yes       any but abort  done      (every point measured; a pause or stop that came as the
//                                     last point ended has nothing left to hold back)
// no        stop           done      (the current point was finished, the rest left out)
// no        pause          paused
// either    abort          aborted   (the current point was discarded)
// no        none           interrupted (the run ended unasked: the daemon is stopping)
SweepState settle(std::optional<SweepRequest> pending, bool finished) {
    if (pending == SweepRequest::kAbort) return SweepState::kAborted;
    if (finished) return SweepState::kDone;
    if (!pending) return SweepState::kInterrupted;
    switch (*pending) {
        case SweepRequest::kStop: return SweepState::kDone;
        case SweepRequest::kPause: return SweepState::kPaused;
        case SweepRequest::kAbort: return SweepState::kAborted;
        case SweepRequest::kResume: break;
    }
    return SweepState::kInterrupted;
}

SweepState afterRestart(SweepState recorded) {
    return recorded == SweepState::kRunning ? SweepState::kInterrupted : recorded;
}

}  // namespace cup::daemon::sweep

// The sweep state machine of API.md: every request in every state, including every refusal
// (−32007 naming the state), and the state a run ends in.
#include <gtest/gtest.h>

#include <string>

#include "sweep_state.h"

namespace cup::daemon::sweep {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Kind = Decision::Kind;
constexpr SweepState kAllStates[] = {SweepState::kRunning, SweepState::kPaused,
                                     SweepState::kInterrupted, SweepState::kDone,
                                     SweepState::kAborted, SweepState::kFailed};
constexpr SweepRequest kAllRequests[] = {SweepRequest::kPause, SweepRequest::kResume,
                                         SweepRequest::kStop, SweepRequest::kAbort};

// The table of API.md, written out independently of decide(): for a sweep with nothing
// pending, what each request leads to ("" = refused).
std::string expected(SweepState s, SweepRequest r) {
    const std::string state = toString(s), request = toString(r);
    if (state == "running") {
        if (request == "pause") return "pending pause, cancel";
        if (request == "stop") return "pending stop";
        if (request == "abort") return "pending abort, cancel";
        return "";
    }
    if (state == "paused" || state == "interrupted") {
        if (request == "resume") return "run";
        if (request == "stop") return "now done";
        if (request == "abort") return "now aborted";
        return "";
    }
    return "";  // done, aborted, failed: nothing moves them
}

std::string render(const Decision& d) {
    switch (d.kind) {
        case Kind::kNow: return std::string("now ") + toString(d.next);
        case Kind::kStartRun: return "run";
        case Kind::kPending:
            return std::string("pending ") + toString(d.pending) + (d.cancelPoint ? ", cancel" : "");
    }
    return "?";
}

TEST(SweepState, EveryRequestInEveryStateWithNothingPending) {
    int refused = 0, allowed = 0;
    for (SweepState s : kAllStates) {
        for (SweepRequest r : kAllRequests) {
            const std::string want = expected(s, r);
            auto d = decide(s, std::nullopt, r, "s-1");
            SCOPED_TRACE(std::string(toString(s)) + " + " + toString(r));
            if (want.empty()) {
                ASSERT_FALSE(d);
                EXPECT_EQ(d.error().code, ErrorCode::kInvalidState);
                EXPECT_EQ(std::get<std::string>(d.error().data.at("state")), toString(s));
                EXPECT_NE(d.error().message.find(toString(s)), std::string::npos) << d.error().message;
                EXPECT_NE(d.error().message.find("s-1"), std::string::npos) << d.error().message;
                ++refused;
            } else {
                ASSERT_TRUE(d) << d.error().message;
                EXPECT_EQ(render(*d), want);
                ++allowed;
            }
        }
    }
    EXPECT_EQ(allowed, 9);
    EXPECT_EQ(refused, 15);
}

TEST(SweepState, WhileARequestIsPendingOnlyAbortMayOvertakeAStop) {
    for (SweepRequest pending : {SweepRequest::kPause, SweepRequest::kStop, SweepRequest::kAbort}) {
        for (SweepRequest r : kAllRequests) {
            SCOPED_TRACE(std::string(toString(pending)) + " pending + " + toString(r));
            auto d = decide(SweepState::kRunning, pending, r, "s-2");
            if (pending == SweepRequest::kStop && r == SweepRequest::kAbort) {
                ASSERT_TRUE(d) << d.error().message;
                EXPECT_EQ(render(*d), "pending abort, cancel");
            } else {
                ASSERT_FALSE(d);
                EXPECT_EQ(d.error().code, ErrorCode::kInvalidState);
                EXPECT_EQ(std::get<std::string>(d.error().data.at("pending")), toString(pending));
            }
        }
    }
}

TEST(SweepState, ARunEndsInTheStateItWasAskedFor) {
    using R = SweepRequest;
    using S = SweepState;
    // not finished
    EXPECT_EQ(settle(std::nullopt, false), S::kInterrupted);
    EXPECT_EQ(settle(R::kPause, false), S::kPaused);
    EXPECT_EQ(settle(R::kStop, false), S::kDone);
    EXPECT_EQ(settle(R::kAbort, false), S::kAborted);
    // every point done: only an abort (which discarded nothing, there being no point left) holds
    EXPECT_EQ(settle(std::nullopt, true), S::kDone);
    EXPECT_EQ(settle(R::kPause, true), S::kDone);
    EXPECT_EQ(settle(R::kStop, true), S::kDone);
    EXPECT_EQ(settle(R::kAbort, true), S::kAborted);
}

TEST(SweepState, ARestartInterruptsOnlyARunningSweep) {
    for (SweepState s : kAllStates) {
        EXPECT_EQ(afterRestart(s), s == SweepState::kRunning ? SweepState::kInterrupted : s) << toString(s);
    }
}

TEST(SweepState, NamesRoundTrip) {
    for (SweepState s : kAllStates) EXPECT_EQ(stateFromString(toString(s)), s);
    for (SweepRequest r : kAllRequests) EXPECT_EQ(requestFromString(toString(r)), r);
    EXPECT_FALSE(stateFromString("Running"));
    EXPECT_FALSE(requestFromString("cancel"));
    EXPECT_TRUE(isFinal(SweepState::kDone));
    EXPECT_TRUE(isFinal(SweepState::kFailed));
    EXPECT_FALSE(isFinal(SweepState::kInterrupted));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon::sweep

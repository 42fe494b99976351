// The job runner's view of "busy": what system.status, source.configure and the test fixtures'
// waitIdle() rely on.
#include <cup/daemon/jobs.h>
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <memory>

namespace cup::daemon {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using std::chrono::seconds;

// A job that runs until the test lets it end, so that what the test sees cannot depend on how
// fast the worker thread is. Declared after the runner, it opens its gate when it goes out of
// scope, so a failed assertion ends the test instead of leaving the runner's join waiting.
struct GatedJob {
    GatedJob() = default;
    GatedJob(const GatedJob&) = delete;
    GatedJob& operator=(const GatedJob&) = delete;
    ~GatedJob() { open(); }

    void open() {
        if (!opened) release.set_value();
        opened = true;
    }

    bool opened = false;
    std::promise<void> release;
    std::shared_future<void> gate = release.get_future().share();
    std::shared_ptr<std::promise<void>> started = std::make_shared<std::promise<void>>();
    std::future<void> startedSignal = started->get_future();

    JobRequest request(std::string kind, JobDone done = {}) {
        return {std::move(kind), Json::object(),
                [gate = gate, started = started](JobContext&) -> Expected<Json> {
                    started->set_value();
                    gate.wait();
                    return Json{{"ran", true}};
                },
                std::move(done)};
    }
};

TEST(JobRunner, AJobIsCurrentFromTheMomentSubmitReturnsNotOnlyOnceItRuns) {
    // The CI failure this guards: a client saw "no job" between submit() and the worker
    // picking the job up, took the daemon for idle, and was then refused with −32003.
    for (int round = 0; round < 200; ++round) {
        JobRunner runner(/*queue=*/false, 4);
        GatedJob job;
        auto id = runner.submit(job.request("calibrate.startup"));
        ASSERT_TRUE(id) << id.error().message;
        auto current = runner.current();
        ASSERT_TRUE(current.has_value()) << "round " << round;
        EXPECT_EQ((*current)["job_id"], *id);
        job.open();
    }
}

TEST(JobRunner, AQueuedJobIsNotCurrentWhileAnotherRuns) {
    JobRunner runner(/*queue=*/true, 4);
    GatedJob first, second;
    auto a = runner.submit(first.request("shot"));
    ASSERT_TRUE(a);
    ASSERT_EQ(first.startedSignal.wait_for(seconds(30)), std::future_status::ready);
    auto b = runner.submit(second.request("shot"));
    ASSERT_TRUE(b);
    EXPECT_EQ((*runner.current())["job_id"], *a);
    EXPECT_EQ((*runner.current())["state"], "running");
    EXPECT_EQ(runner.queueDepth(), 1u);
    first.open();
    second.open();
}

TEST(JobRunner, TheRunnerIsIdleWhenTheDoneCallbackRuns) {
    // `done` sends the reply: a client that submits its next job on the answer must find the
    // instruments free.
    JobRunner runner(/*queue=*/false, 4);
    GatedJob job;
    std::promise<bool> idleInDone;
    auto id = runner.submit(job.request("shot", [&](const Expected<Json>& outcome) {
        idleInDone.set_value(static_cast<bool>(outcome) && !runner.current().has_value());
    }));
    ASSERT_TRUE(id);
    job.open();
    auto done = idleInDone.get_future();
    ASSERT_EQ(done.wait_for(seconds(30)), std::future_status::ready);
    EXPECT_TRUE(done.get());
    auto finished = runner.get(*id);
    ASSERT_TRUE(finished);
    EXPECT_EQ((*finished)["state"], "done");
}

// The outcome handed to `done`, waited for with a bound.
Expected<Json> outcomeOf(JobRunner& runner, JobWork work, const char* kind = "shot") {
    auto outcome = std::make_shared<std::promise<Expected<Json>>>();
    auto id = runner.submit({kind, Json::object(), std::move(work),
                             [outcome](const Expected<Json>& r) { outcome->set_value(r); }});
    if (!id) return fail(std::move(id).error());
    auto f = outcome->get_future();
    if (f.wait_for(seconds(30)) != std::future_status::ready) return Error::internal("no outcome");
    return f.get();
}

TEST(JobRunner, AJobThatThrowsFailsAloneWithTheInternalCodeAndItsId) {
    // Before: the exception left the worker thread and std::terminate ended the daemon.
    JobRunner runner(/*queue=*/false, 4);
    auto thrown = outcomeOf(runner, [](JobContext&) -> Expected<Json> {
        Json null;
        return Json(null.value("reconstruction", 0));  // nlohmann's type_error.306
    });
    ASSERT_FALSE(thrown);
    EXPECT_EQ(thrown.error().code, ErrorCode::kInternal);
    const std::string jobId = std::get<std::string>(thrown.error().data.at("job_id"));
    EXPECT_NE(thrown.error().message.find(jobId), std::string::npos) << thrown.error().message;
    EXPECT_NE(thrown.error().message.find("type_error"), std::string::npos) << thrown.error().message;
    auto record = runner.get(jobId);
    ASSERT_TRUE(record);
    EXPECT_EQ((*record)["state"], "failed");
    EXPECT_EQ((*record)["error"]["code"], -32603);
    EXPECT_FALSE(runner.current().has_value());

    // The worker is still there for the next job, and so for anything thrown that is no
    // std::exception.
    auto odd = outcomeOf(runner, [](JobContext&) -> Expected<Json> { throw 42; });
    ASSERT_FALSE(odd);
    EXPECT_EQ(odd.error().code, ErrorCode::kInternal);
    auto next = outcomeOf(runner, [](JobContext&) -> Expected<Json> { return Json{{"ran", true}}; });
    ASSERT_TRUE(next) << next.error().message;
    EXPECT_EQ((*next)["ran"], true);
}

TEST(JobRunner, ACompletionHandlerThatThrowsLeavesTheRunnerWorking) {
    JobRunner runner(/*queue=*/true, 4);  // the second job waits for the first
    auto id = runner.submit({"shot", Json::object(),
                             [](JobContext&) -> Expected<Json> { return Json{{"ran", 1}}; },
                             [](const Expected<Json>&) { throw std::runtime_error("reply failed"); }});
    ASSERT_TRUE(id);
    auto next = outcomeOf(runner, [](JobContext&) -> Expected<Json> { return Json{{"ran", 2}}; });
    ASSERT_TRUE(next) << next.error().message;
    EXPECT_EQ((*next)["ran"], 2);
    auto first = runner.get(*id);
    ASSERT_TRUE(first);
    EXPECT_EQ((*first)["state"], "done");
}

TEST(JobRunner, TheHistoryOfEndedJobsIsBoundedInBytes) {
    // 400-byte results under a 1000-byte budget: two at most stay, the newest always.
    JobRunner runner(/*queue=*/false, 4, /*historyBytes=*/1000);
    std::vector<std::string> ids;
    for (int k = 0; k < 6; ++k) {
        auto outcome = outcomeOf(runner, [k](JobContext& job) -> Expected<Json> {
            return Json{{"id", job.id}, {"k", k}, {"blob", std::string(400, 'x')}};
        });
        ASSERT_TRUE(outcome) << outcome.error().message;
        ids.push_back((*outcome)["id"].get<std::string>());
    }
    std::size_t kept = 0;
    for (const auto& id : ids) kept += runner.get(id) ? 1 : 0;
    EXPECT_GE(kept, 1u);
    EXPECT_LE(kept, 2u);
    EXPECT_TRUE(runner.get(ids.back())) << "the newest job must stay";
    EXPECT_FALSE(runner.get(ids.front()));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon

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

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon

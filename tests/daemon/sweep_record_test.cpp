// The sweep record on disk: written whole, read back field for field, and refused with a
// message when it is not a record.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "sweep_record.h"
#include "temp_dir.h"

namespace cup::daemon::sweep {
namespace {
namespace CUP_TEST_FILE_SCOPE {

SweepRecord sample() {
    SweepRecord r;
    r.id = "20261213-120102-0007";
    r.created = "2026-12-13T12:01:02.000Z";
    r.updated = "2026-12-13T12:03:00.000Z";
    r.state = SweepState::kPaused;
    r.request = {{"start_fs", -20}, {"stop_fs", 20}, {"step_fs", 20}, {"iterations", 10}};
    r.plan.delaysFs = {-20, 0, 20};
    r.plan.shotsPerPoint = 2;
    r.plan.onError = OnError::kRetry;
    r.plan.retries = 3;
    r.shotParams = {{"iterations", 10}};
    r.source = {{"l1", 1}, {"l2", -1}, {"tau_ps", 40}, {"tau0_fs", 48}};
    r.frameIntervalPs = 2;
    PointRecord p;
    p.index = 0;
    p.delayFs = -20;
    p.shotIds = {"a-1", "a-2"};
    p.files = {"/d/shots/a-1.h5", "/d/shots/a-2.h5"};
    p.untrustedShotIds = {"a-2"};
    p.omegaDegPerPs = -0.83;
    p.omegaStderrDegPerPs = 0.002;
    p.theoryOmegaDegPerPs = -0.8274;
    p.attempts = 3;
    p.time = "2026-12-13T12:02:00.000Z";
    p.error = {{"code", -32002}, {"message", "camera timed out"}};
    r.points.push_back(p);
    PointRecord q;
    q.index = 1;
    q.delayFs = 0;
    q.status = "failed";  // not analysed: Ω stays NaN (null in JSON)
    q.trusted = false;
    r.points.push_back(q);
    return r;
}

TEST(SweepRecord, SavedAndLoadedBackFieldForField) {
    test::TempDir dir;
    const SweepRecord r = sample();
    ASSERT_TRUE(saveRecord(dir.path(), r));
    const auto file = std::filesystem::path(dir.path()) / "sweep-20261213-120102-0007.json";
    ASSERT_TRUE(std::filesystem::exists(file));
    EXPECT_FALSE(std::filesystem::exists(file.string() + ".tmp"));
    auto back = loadRecord(file);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->id, r.id);
    EXPECT_EQ(back->state, SweepState::kPaused);
    EXPECT_EQ(back->plan.delaysFs, r.plan.delaysFs);
    EXPECT_EQ(back->plan.shotsPerPoint, 2);
    EXPECT_EQ(back->plan.onError, OnError::kRetry);
    EXPECT_EQ(back->plan.retries, 3);
    EXPECT_EQ(back->request, r.request);
    EXPECT_EQ(back->shotParams, r.shotParams);
    EXPECT_EQ(back->source, r.source);
    ASSERT_EQ(back->points.size(), 2u);
    EXPECT_EQ(back->points[0].shotIds, r.points[0].shotIds);
    EXPECT_EQ(back->points[0].files, r.points[0].files);
    EXPECT_EQ(back->points[0].untrustedShotIds, std::vector<std::string>{"a-2"});
    EXPECT_TRUE(back->points[0].trusted);
    EXPECT_FALSE(back->points[1].trusted);
    EXPECT_DOUBLE_EQ(back->points[0].omegaDegPerPs, -0.83);
    EXPECT_DOUBLE_EQ(back->points[0].omegaStderrDegPerPs, 0.002);
    EXPECT_EQ(back->points[0].attempts, 3);
    EXPECT_EQ(back->points[0].error, r.points[0].error);
    EXPECT_EQ(back->points[1].status, "failed");
    EXPECT_TRUE(std::isnan(back->points[1].omegaDegPerPs));
    EXPECT_EQ(back->okPoints(), 1u);
    EXPECT_FALSE(back->finished());
    // What was written is what toJson makes of what was read: nothing lost either way.
    EXPECT_EQ(toJson(*back), toJson(r));
}

TEST(SweepRecord, FileNamesAndIds) {
    EXPECT_EQ(sweepFileName("x-1"), "sweep-x-1.json");
    EXPECT_EQ(sweepIdFromFileName("sweep-x-1.json"), "x-1");
    EXPECT_FALSE(sweepIdFromFileName("sweep-.json"));
    EXPECT_FALSE(sweepIdFromFileName("sweep-x-1.json.tmp"));
    EXPECT_FALSE(sweepIdFromFileName("x-1.h5"));
}

TEST(SweepRecord, NotARecordIsRefusedWithItsName) {
    test::TempDir dir;
    const auto file = std::filesystem::path(dir.path()) / "sweep-bad.json";
    for (const std::string& text : {std::string("{not json"), std::string(R"({"format":"other"})"),
                                   std::string(R"({"format":"cupd-sweep-1","sweep_id":"bad"})")}) {
        std::ofstream(file) << text;
        auto r = loadRecord(file);
        ASSERT_FALSE(r) << text;
        EXPECT_NE(r.error().describe().find(file.string()), std::string::npos) << r.error().describe();
    }
    // Points out of order would let a resume redo or skip one.
    Json j = toJson(sample());
    j["points"][1]["index"] = 5;
    auto r = recordFromJson(j, "rec");
    ASSERT_FALSE(r);
    EXPECT_EQ(std::get<std::string>(r.error().data.at("field")), "rec.points");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon::sweep

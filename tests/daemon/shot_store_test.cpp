#include <cup/daemon/shot_store.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <set>
#include <thread>

#include <grp.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "shot_fixtures.h"
#include "shot_index.h"
#include "temp_dir.h"

namespace cup::daemon {
namespace {
namespace CUP_TEST_FILE_SCOPE {

namespace fs = std::filesystem;
using test::formulaShot;
using test::TempDir;

std::unique_ptr<ShotStore> openStore(const fs::path& dir, bool sync = false) {
    auto store = ShotStore::open(dir, StoreOptions{sync});
    EXPECT_TRUE(store) << store.error().message;
    return store ? std::move(*store) : nullptr;
}

std::vector<fs::path> filesIn(const fs::path& folder) {
    std::vector<fs::path> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(folder, ec)) {
        if (e.is_regular_file()) out.push_back(e.path().filename());
    }
    std::sort(out.begin(), out.end());
    return out;
}

bool anyEndsWith(const std::vector<fs::path>& files, const std::string& suffix) {
    return std::any_of(files.begin(), files.end(), [&](const fs::path& p) {
        const std::string s = p.string();
        return s.size() >= suffix.size() &&
               s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
    });
}

std::string readAll(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeBytes(const fs::path& file, const std::string& bytes) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out << bytes;
}

void expectSameImage(const std::optional<core::Image>& a, const std::optional<core::Image>& b) {
    ASSERT_EQ(a.has_value(), b.has_value());
    if (!a) return;
    ASSERT_EQ(a->height(), b->height());
    ASSERT_EQ(a->width(), b->width());
    EXPECT_EQ(std::memcmp(a->data(), b->data(), a->size() * sizeof(float)), 0);
}

void expectSameRecord(const ShotRecord& got, const ShotRecord& want) {
    EXPECT_EQ(got.raw.height, want.raw.height);
    EXPECT_EQ(got.raw.width, want.raw.width);
    EXPECT_EQ(got.raw.pixels, want.raw.pixels);
    EXPECT_EQ(got.mask, want.mask);
    EXPECT_EQ(got.maskHeight, want.maskHeight);
    EXPECT_EQ(got.maskWidth, want.maskWidth);
    expectSameImage(got.calibratedMask, want.calibratedMask);
    expectSameImage(got.dark, want.dark);
    ASSERT_EQ(got.cube.has_value(), want.cube.has_value());
    if (want.cube) {
        ASSERT_EQ(got.cube->shape(), want.cube->shape());
        EXPECT_EQ(std::memcmp(got.cube->data(), want.cube->data(), want.cube->size() * 4), 0);
    }
    EXPECT_EQ(got.timesPs, want.timesPs);
    EXPECT_EQ(got.anglesDeg, want.anglesDeg);
    EXPECT_EQ(got.deviceSettings, want.deviceSettings);
    EXPECT_EQ(got.reconstruction, want.reconstruction);
    EXPECT_EQ(got.effectiveConfig, want.effectiveConfig);
    EXPECT_EQ(got.softwareVersion, want.softwareVersion);
}

TEST(ShotStore, SaveAndLoadRoundTripEveryDatasetAndAttribute) {
    TempDir dir;
    auto store = openStore(dir.path());
    ShotRecord record = formulaShot();
    record.summary["time"] = "2026-12-13T12:01:02.000Z";
    const ShotRecord want = record;

    auto saved = store->save(record);
    ASSERT_TRUE(saved) << saved.error().message;
    const std::string id = saved->stem().string();
    EXPECT_EQ(saved->parent_path(), fs::absolute(dir.path()) / "shots");
    EXPECT_EQ(saved->extension(), ".h5");
    EXPECT_TRUE(fs::exists(*saved));

    auto loaded = store->load(id);
    ASSERT_TRUE(loaded) << loaded.error().message;
    EXPECT_EQ(loaded->shotId, id);
    expectSameRecord(*loaded, want);

    nlohmann::json summary = want.summary;
    summary["shot_id"] = id;
    summary["file"] = saved->string();
    EXPECT_EQ(loaded->summary, summary);

    auto listed = store->summary(id);
    ASSERT_TRUE(listed);
    EXPECT_EQ((*listed)["file"], saved->string());
    EXPECT_EQ((*listed)["time"], "2026-12-13T12:01:02.000Z");
    EXPECT_EQ((*listed)["recons"], nlohmann::json::array());
    EXPECT_EQ((*listed)["analysis"]["omega_deg_per_ps"], 1.2411);
    EXPECT_EQ(store->size(), 1u);
}

TEST(ShotStore, OptionalDatasetsMayBeAbsent) {
    TempDir dir;
    auto store = openStore(dir.path());
    ShotRecord record = formulaShot();
    record.cube.reset();
    record.dark.reset();
    record.calibratedMask.reset();
    record.timesPs.clear();
    record.anglesDeg.clear();
    auto saved = store->save(record);
    ASSERT_TRUE(saved) << saved.error().message;
    auto loaded = store->load(saved->stem().string());
    ASSERT_TRUE(loaded) << loaded.error().message;
    EXPECT_FALSE(loaded->cube);
    EXPECT_FALSE(loaded->dark);
    EXPECT_FALSE(loaded->calibratedMask);
    EXPECT_TRUE(loaded->timesPs.empty());
    EXPECT_EQ(loaded->raw.pixels, record.raw.pixels);
    // A summary that was not given at all still gets the store's fields.
    ShotRecord bare;
    bare.raw = record.raw;
    auto second = store->save(bare);
    ASSERT_TRUE(second);
    auto s = store->summary(second->stem().string());
    ASSERT_TRUE(s);
    EXPECT_TRUE((*s)["time"].is_string());
    EXPECT_EQ((*s)["shot_id"], second->stem().string());
}

TEST(ShotStore, IndexIsRebuiltWhenReopened) {
    TempDir dir;
    std::vector<std::string> ids;
    std::vector<nlohmann::json> before;
    {
        auto store = openStore(dir.path());
        for (int i = 0; i < 3; ++i) {
            ShotRecord r = formulaShot(8, 8, 2, 4, 4);
            r.summary["label"] = "shot " + std::to_string(i);
            auto saved = store->save(r);
            ASSERT_TRUE(saved) << saved.error().message;
            ids.push_back(saved->stem().string());
        }
        before = store->list(0);
    }
    auto store = openStore(dir.path());
    EXPECT_EQ(store->openReport().shots, 3u);
    EXPECT_TRUE(store->openReport().incomplete.empty());
    EXPECT_TRUE(store->openReport().unreadable.empty());
    EXPECT_TRUE(store->openReport().writable);
    EXPECT_EQ(store->size(), 3u);
    EXPECT_EQ(store->list(0), before);
    auto loaded = store->load(ids[1]);
    ASSERT_TRUE(loaded);
    EXPECT_EQ(loaded->summary["label"], "shot 1");
    // New ids keep sorting after the ones found on disk.
    const std::string next = store->newShotId();
    EXPECT_GT(next, ids.back());
}

TEST(ShotStore, LeftoverTemporaryFileIsNeverListedAndReportedOnce) {
    TempDir dir;
    std::string half;
    {
        auto store = openStore(dir.path());
        auto saved = store->save(formulaShot());
        ASSERT_TRUE(saved);
        const std::string whole = readAll(*saved);
        half = whole.substr(0, whole.size() / 2);
    }
    const fs::path shots = dir.path() / "shots";
    writeBytes(shots / "20261213-120102-0099.h5.tmp", half);  // what a crash mid-write leaves
    writeBytes(shots / "20261213-120102-0100.h5.tmp", "");

    auto store = openStore(dir.path());
    const auto& report = store->openReport();
    ASSERT_EQ(report.incomplete.size(), 2u);
    EXPECT_NE(report.incomplete[0].find("20261213-120102-0099.h5.tmp"), std::string::npos);
    EXPECT_EQ(report.shots, 1u);
    EXPECT_TRUE(report.unreadable.empty());
    EXPECT_TRUE(report.problems.empty());
    for (const auto& s : store->list(0)) {
        EXPECT_EQ(s["file"].get<std::string>().find(".tmp"), std::string::npos);
    }
    EXPECT_EQ(store->size(), 1u);
    EXPECT_FALSE(anyEndsWith(filesIn(shots), ".tmp"));
    EXPECT_EQ(filesIn(shots / "incomplete").size(), 2u);
    // Its id is taken: a new id does not collide with the leftover's.
    EXPECT_GT(store->newShotId(), "20261213-120102-0100");
    store.reset();

    auto again = openStore(dir.path());
    EXPECT_TRUE(again->openReport().incomplete.empty());
    EXPECT_EQ(again->size(), 1u);
}

TEST(ShotStore, DamagedFilesAreReportedUnreadableAtOpen) {
    TempDir dir;
    std::string whole;
    {
        auto store = openStore(dir.path());
        auto saved = store->save(formulaShot());
        ASSERT_TRUE(saved);
        whole = readAll(*saved);
    }
    const fs::path shots = dir.path() / "shots";
    writeBytes(shots / "20200101-000000-0001.h5", "this is not HDF5 at all");
    writeBytes(shots / "20200101-000000-0002.h5", whole.substr(0, whole.size() / 3));
    writeBytes(shots / "20200101-000000-0003.h5", "");
    writeBytes(shots / "20200101-000000-0004.h5", whole.substr(0, 600));
    writeBytes(shots / "not a shot.h5", whole);
    writeBytes(shots / "notes.txt", "left alone");

    auto store = openStore(dir.path());
    const auto& report = store->openReport();
    EXPECT_EQ(report.shots, 1u);
    ASSERT_EQ(report.unreadable.size(), 5u);
    for (const auto& u : report.unreadable) {
        EXPECT_EQ(u.rfind("cannot read " + shots.string(), 0), 0u) << u;
        EXPECT_GT(u.size(), shots.string().size() + 30) << "says why: " << u;
    }
    EXPECT_EQ(store->size(), 1u);
    EXPECT_TRUE(fs::exists(shots / "notes.txt"));
}

TEST(ShotStore, CorruptedBytesInsideAFileNeverCrash) {
    TempDir dir;
    std::string whole;
    fs::path saved;
    {
        auto store = openStore(dir.path());
        auto s = store->save(formulaShot());
        ASSERT_TRUE(s);
        saved = *s;
        whole = readAll(saved);
    }
    std::mt19937 rng(11);
    for (int round = 0; round < 12; ++round) {
        std::string damaged = whole;
        const std::size_t at = rng() % damaged.size();
        const std::size_t length = std::min<std::size_t>(1 + rng() % 512, damaged.size() - at);
        for (std::size_t k = 0; k < length; ++k) damaged[at + k] = static_cast<char>(rng());
        writeBytes(saved, damaged);
        auto store = openStore(dir.path());
        if (store->size() == 1) {
            auto loaded = store->load(saved.stem().string());  // either reads or says why
            if (!loaded) {
                EXPECT_EQ(loaded.error().code, ErrorCode::kInternal);
            }
        } else {
            EXPECT_EQ(store->openReport().unreadable.size(), 1u);
        }
    }
}

TEST(ShotStore, LoadOfAFileDamagedAfterOpenNamesTheFile) {
    TempDir dir;
    auto store = openStore(dir.path());
    auto saved = store->save(formulaShot());
    ASSERT_TRUE(saved);
    fs::resize_file(*saved, 200);
    auto loaded = store->load(saved->stem().string());
    ASSERT_FALSE(loaded);
    EXPECT_EQ(loaded.error().code, ErrorCode::kInternal);
    EXPECT_NE(loaded.error().message.find(saved->string()), std::string::npos);
    EXPECT_EQ(store->load("20000101-000000-0001").error().code, ErrorCode::kNotFound);
    EXPECT_EQ(store->summary("nope").error().code, ErrorCode::kNotFound);
}

TEST(ShotStore, UnwritableFolderIsAClearErrorAndTheStoreStaysUsable) {
    TempDir dir;
    auto store = openStore(dir.path());
    const fs::path shots = dir.path() / "shots";
    fs::permissions(shots, fs::perms::owner_read | fs::perms::owner_exec);
    if (::access(shots.c_str(), W_OK) == 0) {
        fs::permissions(shots, fs::perms::owner_all);
        GTEST_SKIP() << "running as root: chmod does not stop this process writing";
    }
    auto failed = store->save(formulaShot());
    ASSERT_FALSE(failed);
    EXPECT_EQ(failed.error().code, ErrorCode::kInternal);
    EXPECT_NE(failed.error().message.find(shots.string()), std::string::npos)
        << failed.error().message;
    EXPECT_NE(failed.error().message.find(std::strerror(EACCES)), std::string::npos)
        << failed.error().message;
    EXPECT_EQ(store->size(), 0u);

    auto reopened = openStore(dir.path());
    EXPECT_FALSE(reopened->openReport().writable);

    fs::permissions(shots, fs::perms::owner_all);
    EXPECT_TRUE(filesIn(shots).empty());
    auto saved = store->save(formulaShot());
    ASSERT_TRUE(saved) << saved.error().message;
    EXPECT_EQ(store->size(), 1u);
}

// The same as root, where chmod cannot stop us: a child process drops to nobody and saves into
// the root-owned folder (real EACCES), reporting back through its exit status and a pipe.
TEST(ShotStore, UnwritableFolderForAnotherUserIsAClearError) {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to become another user (the chmod case ran)";
    TempDir dir;
    auto store = openStore(dir.path());
    fs::permissions(dir.path(), fs::perms::owner_all | fs::perms::group_read |
                                    fs::perms::group_exec | fs::perms::others_read |
                                    fs::perms::others_exec);
    const ShotRecord record = formulaShot();
    int pipeFds[2];
    ASSERT_EQ(::pipe(pipeFds), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
        ::close(pipeFds[0]);
        if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) _exit(3);
        auto failed = store->save(record);
        const std::string message = failed ? std::string("saved") : failed.error().message;
        (void)!::write(pipeFds[1], message.data(), message.size());
        const bool good = !failed && failed.error().code == ErrorCode::kInternal &&
                          message.find((dir.path() / "shots").string()) != std::string::npos &&
                          message.find(std::strerror(EACCES)) != std::string::npos;
        _exit(good ? 0 : 1);
    }
    ::close(pipeFds[1]);
    std::string message;
    char buffer[512];
    for (ssize_t n; (n = ::read(pipeFds[0], buffer, sizeof buffer)) > 0;) {
        message.append(buffer, static_cast<std::size_t>(n));
    }
    ::close(pipeFds[0]);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << message;
    EXPECT_TRUE(filesIn(dir.path() / "shots").empty());
    // The parent, still root, is not affected.
    auto saved = store->save(record);
    ASSERT_TRUE(saved) << saved.error().message;
}

TEST(ShotStore, ANameHeldByAnUnreadableFileIsNeverReused) {
    TempDir dir;
    fs::create_directories(dir.path() / "shots");
    writeBytes(dir.path() / "shots" / "29991231-235959-0001.h5", "damaged");
    auto store = openStore(dir.path());
    ASSERT_EQ(store->openReport().unreadable.size(), 1u);
    EXPECT_GT(store->newShotId(), "29991231-235959-0001");
    ShotRecord r = formulaShot(4, 4, 1, 2, 2);
    r.shotId = "29991231-235959-0001";
    auto saved = store->save(r);
    ASSERT_FALSE(saved);
    EXPECT_EQ(saved.error().code, ErrorCode::kInvalidState);
    EXPECT_EQ(readAll(dir.path() / "shots" / "29991231-235959-0001.h5"), "damaged");
}

// Works as root too: the shots folder cannot be created because a file holds its name.
TEST(ShotStore, MissingShotsFolderIsAClearErrorAndTheStoreStaysUsable) {
    TempDir dir;
    writeBytes(dir.path() / "shots", "a file where the folder should be");
    auto store = openStore(dir.path());
    EXPECT_FALSE(store->openReport().writable);
    ASSERT_FALSE(store->openReport().problems.empty());
    auto failed = store->save(formulaShot());
    ASSERT_FALSE(failed);
    EXPECT_EQ(failed.error().code, ErrorCode::kInternal);
    EXPECT_NE(failed.error().message.find((dir.path() / "shots").string()), std::string::npos)
        << failed.error().message;
    EXPECT_EQ(store->size(), 0u);

    fs::remove(dir.path() / "shots");
    auto saved = store->save(formulaShot());
    ASSERT_TRUE(saved) << saved.error().message;
    EXPECT_EQ(store->list(0).size(), 1u);
}

// A full disk, as write(2) reports it: RLIMIT_FSIZE makes writes past the limit fail with
// EFBIG the same way ENOSPC fails them, and needs no privileges or small file system.
TEST(ShotStore, DiskFullIsAClearErrorAndLeavesNothingBehind) {
    TempDir dir;
    auto store = openStore(dir.path());
    ShotRecord big = test::realisticShot(8, 128);
    auto* previous = std::signal(SIGXFSZ, SIG_IGN);
    rlimit old{};
    ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
    rlimit small = old;
    small.rlim_cur = 64 * 1024;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
    auto failed = store->save(big);
    setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, previous);

    ASSERT_FALSE(failed);
    EXPECT_EQ(failed.error().code, ErrorCode::kInternal);
    const std::string& message = failed.error().message;
    EXPECT_NE(message.find((dir.path() / "shots").string()), std::string::npos) << message;
    EXPECT_NE(message.find(std::strerror(EFBIG)), std::string::npos) << message;
    EXPECT_TRUE(filesIn(dir.path() / "shots").empty()) << "no *.h5 and no *.tmp left";
    EXPECT_EQ(store->size(), 0u);

    auto saved = store->save(big);
    ASSERT_TRUE(saved) << saved.error().message;
    EXPECT_EQ(store->size(), 1u);
}

TEST(ShotStore, ListIsNewestFirstWithLimitAndBefore) {
    TempDir dir;
    auto store = openStore(dir.path());
    std::vector<std::string> ids;
    for (int i = 0; i < 5; ++i) {
        auto saved = store->save(formulaShot(4, 4, 1, 2, 2));
        ASSERT_TRUE(saved);
        ids.push_back(saved->stem().string());
    }
    EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
    auto idsOf = [](const std::vector<nlohmann::json>& list) {
        std::vector<std::string> out;
        for (const auto& s : list) out.push_back(s["shot_id"]);
        return out;
    };
    EXPECT_EQ(idsOf(store->list(0)),
              (std::vector<std::string>{ids[4], ids[3], ids[2], ids[1], ids[0]}));
    EXPECT_EQ(idsOf(store->list(2)), (std::vector<std::string>{ids[4], ids[3]}));
    EXPECT_EQ(idsOf(store->list(2, ids[3])), (std::vector<std::string>{ids[2], ids[1]}));
    EXPECT_EQ(idsOf(store->list(10, ids[1])), (std::vector<std::string>{ids[0]}));
    EXPECT_TRUE(store->list(10, ids[0]).empty());
    EXPECT_TRUE(store->list(10, std::string("0")).empty());
    EXPECT_EQ(store->list(10, std::string("~")).size(), 5u);  // sorts after every id
}

TEST(ShotStore, IdsAreValidatedAndNeverReused) {
    TempDir dir;
    auto store = openStore(dir.path());
    ShotRecord r = formulaShot(4, 4, 1, 2, 2);
    r.shotId = "../escape";
    EXPECT_EQ(store->save(r).error().code, ErrorCode::kInvalidParams);
    r.shotId = "calibration-a";
    ASSERT_TRUE(store->save(r));
    auto again = store->save(r);
    ASSERT_FALSE(again);
    EXPECT_EQ(again.error().code, ErrorCode::kInvalidState);
    std::set<std::string> seen;
    for (int i = 0; i < 200; ++i) EXPECT_TRUE(seen.insert(store->newShotId()).second);
}

TEST(ShotStore, ReconstructionsAreSavedBesideTheShotAndListedUnderIt) {
    TempDir dir;
    std::string id;
    {
        auto store = openStore(dir.path());
        auto saved = store->save(formulaShot());
        ASSERT_TRUE(saved);
        id = saved->stem().string();
        EXPECT_EQ(store->saveReconstruction("20000101-000000-0001", formulaShot()).error().code,
                  ErrorCode::kNotFound);
        ShotRecord recon = formulaShot();
        recon.reconstruction = {{"algorithm", "gap-tv"}, {"iterations", 40}};
        recon.summary["reconstruction"] = recon.reconstruction;
        auto first = store->saveReconstruction(id, recon);
        ASSERT_TRUE(first) << first.error().message;
        EXPECT_EQ(first->filename().string(), id + ".recon-1.h5");
        auto second = store->saveReconstruction(id, recon);
        ASSERT_TRUE(second);
        EXPECT_EQ(second->filename().string(), id + ".recon-2.h5");
        EXPECT_EQ(store->size(), 1u);
        auto s = store->summary(id);
        ASSERT_TRUE(s);
        ASSERT_EQ((*s)["recons"].size(), 2u);
        EXPECT_EQ((*s)["recons"][1]["k"], 2);
        EXPECT_EQ((*s)["recons"][1]["file"], second->string());
        EXPECT_EQ((*s)["recons"][0]["reconstruction"]["algorithm"], "gap-tv");
    }
    auto store = openStore(dir.path());
    EXPECT_EQ(store->size(), 1u);
    EXPECT_EQ(store->list(0).size(), 1u);
    auto s = store->summary(id);
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["recons"].size(), 2u);
    auto recon = store->loadReconstruction(id, 1);
    ASSERT_TRUE(recon) << recon.error().message;
    EXPECT_TRUE(recon->raw.pixels.empty()) << "a reconstruction file has no /raw";
    EXPECT_TRUE(recon->cube);
    EXPECT_EQ(recon->reconstruction["algorithm"], "gap-tv");
    EXPECT_EQ(store->loadReconstruction(id, 3).error().code, ErrorCode::kNotFound);
}

// limits.shot_index_bytes: past the budget the oldest summaries live only in their files, and
// shot.get and shot.list read them back: what they serve is the same as with every summary
// kept (a store opened on the same folder without a budget is the second implementation).
TEST(ShotStore, ABoundedIndexServesTheSameSummariesFromTheFiles) {
    TempDir dir;
    std::vector<std::string> ids;
    {
        StoreOptions bounded{false};
        bounded.summaryBudgetBytes = 1;  // every summary but none fits: all read back
        auto store = ShotStore::open(dir.path(), bounded);
        ASSERT_TRUE(store);
        for (int i = 0; i < 4; ++i) {
            auto saved = (*store)->save(formulaShot(4, 4, 1, 2, 2));
            ASSERT_TRUE(saved);
            ids.push_back(saved->stem().string());
        }
        ShotRecord recon = formulaShot();
        recon.summary["reconstruction"] = {{"algorithm", "gap-tv"}};
        ASSERT_TRUE((*store)->saveReconstruction(ids[0], recon));
    }
    StoreOptions unbounded{false};
    unbounded.summaryBudgetBytes = 0;
    auto all = ShotStore::open(dir.path(), unbounded);
    ASSERT_TRUE(all);
    for (std::size_t budget : {std::size_t{1}, std::size_t{1500}, std::size_t{64} << 20}) {
        StoreOptions options{false};
        options.summaryBudgetBytes = budget;
        auto store = ShotStore::open(dir.path(), options);
        ASSERT_TRUE(store);
        EXPECT_EQ((*store)->list(0), (*all)->list(0)) << "budget " << budget;
        EXPECT_EQ((*store)->list(2, ids[2]), (*all)->list(2, ids[2])) << "budget " << budget;
        for (const auto& id : ids) {
            auto bounded = (*store)->summary(id);
            ASSERT_TRUE(bounded) << bounded.error().message;
            EXPECT_EQ(*bounded, *(*all)->summary(id)) << id << " at budget " << budget;
        }
        EXPECT_EQ((*(*store)->summary(ids[0]))["recons"][0]["reconstruction"]["algorithm"], "gap-tv");
    }
}

TEST(ShotIndex, HoldsTheNewestSummariesWithinItsBudget) {
    storage::ShotIndex index;
    const nlohmann::json summary = {{"label", std::string(200, 'x')}};
    const std::size_t each = summary.dump().size();
    index.setSummaryBudget(3 * each);
    // Added out of order, as a scan of a folder finds them.
    for (const char* id : {"20260101-000003-0001", "20260101-000001-0001", "20260101-000005-0001",
                           "20260101-000002-0001", "20260101-000004-0001"}) {
        index.addShot(id, storage::ShotEntry{std::string(id) + ".h5", summary, {}});
        EXPECT_LE(index.heldSummaryBytes(), 3 * each);
    }
    const auto newest = index.newest(0, std::nullopt);
    ASSERT_EQ(newest.size(), 5u);
    // Held: a run of the newest; let go: the oldest, which keep their files.
    std::size_t held = 0;
    bool seenLetGo = false;
    for (const auto& entry : newest) {
        if (entry.summaryHeld) {
            EXPECT_FALSE(seenLetGo) << "a held summary older than one let go";
            EXPECT_EQ(entry.summary, summary);
            ++held;
        } else {
            seenLetGo = true;
            EXPECT_TRUE(entry.summary.is_null());
            EXPECT_FALSE(entry.file.empty());
        }
    }
    EXPECT_GE(held, 1u);
    EXPECT_LE(held, 3u);
    EXPECT_EQ(index.heldSummaryBytes(), held * each);
    // A shot added later that is newer is held, and the budget still holds.
    index.addShot("20260101-000006-0001", storage::ShotEntry{"6.h5", summary, {}});
    EXPECT_TRUE(index.find("20260101-000006-0001")->summaryHeld);
    EXPECT_LE(index.heldSummaryBytes(), 3 * each);
}

TEST(ShotStore, ConcurrentSavesOfDifferentShotsAreSafe) {
    TempDir dir;
    auto store = openStore(dir.path());
    constexpr int kThreads = 4;
    constexpr int kEach = 5;
    std::atomic<int> failures{0};
    std::vector<std::thread> threads;
    std::vector<std::vector<std::string>> ids(kThreads);
    for (int t = 0; t < kThreads; ++t) {
        threads.emplace_back([&, t] {
            for (int i = 0; i < kEach; ++i) {
                ShotRecord r = formulaShot(32, 32, 4, 16, 16);
                r.summary["label"] = "thread " + std::to_string(t) + " shot " + std::to_string(i);
                auto saved = store->save(r);
                if (!saved) {
                    ++failures;
                    continue;
                }
                ids[static_cast<std::size_t>(t)].push_back(saved->stem().string());
                (void)store->list(3);
                auto loaded = store->load(saved->stem().string());
                if (!loaded || loaded->summary["label"] != r.summary["label"]) ++failures;
            }
        });
    }
    for (auto& t : threads) t.join();
    EXPECT_EQ(failures.load(), 0);
    std::set<std::string> unique;
    for (const auto& v : ids) unique.insert(v.begin(), v.end());
    EXPECT_EQ(unique.size(), static_cast<std::size_t>(kThreads * kEach));
    EXPECT_EQ(store->size(), unique.size());
    store.reset();
    EXPECT_EQ(openStore(dir.path())->size(), unique.size());
}

// The default geometry: 32×256×256 float cube, 287×256 raw frame, synced to disk. Prints the
// times (the brief's target: a save well under 100 ms).
// How fast: bench/src/store_bench.cpp (cup-store-bench), against a plain write + fsync of the
// same bytes. Here: what the default shot becomes on disk.
TEST(ShotStore, TheDefaultShotRoundTripsSyncedAndCompressesItsArrays) {
    TempDir dir;
    auto store = openStore(dir.path(), /*sync=*/true);
    const ShotRecord record = test::realisticShot();
    ShotRecord copy = record;
    auto saved = store->save(std::move(copy));
    ASSERT_TRUE(saved) << saved.error().message;
    auto loaded = store->load(saved->stem().string());
    ASSERT_TRUE(loaded);
    ASSERT_EQ(std::memcmp(loaded->cube->data(), record.cube->data(), record.cube->size() * 4), 0);
    const double arrays = 32.0 * 256 * 256 * 4 + 287.0 * 256 * 2 * 2 + 256.0 * 256 * 5;
    const auto bytes = static_cast<double>(fs::file_size(*saved));
    std::printf("32x256x256 shot: file %.2f MB for %.2f MB of arrays\n", bytes / 1e6, arrays / 1e6);
    // The reconstruction's noise bits do not compress much; the raw frame and masks do.
    EXPECT_LT(bytes, arrays);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon

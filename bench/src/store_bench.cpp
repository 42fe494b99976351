// `cup-store-bench`: how long the shot store takes to save (synced) and load the default shot
// (32×256×256 cube, 287×256 raw), against a baseline in the same run: the same array bytes
// written to one file and fsync'ed, and read back. What shot.acquire's `save` stage costs
// beyond the disk itself.
#include <benchmark/benchmark.h>
#include <cup/daemon/shot_store.h>
#include <fcntl.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "shot_fixtures.h"

namespace {

namespace fs = std::filesystem;
using cup::daemon::ShotRecord;
using cup::daemon::ShotStore;

// A folder of its own per benchmark, removed however the benchmark ends.
class ScratchDir {
public:
    explicit ScratchDir(const std::string& name)
        : path_(fs::temp_directory_path() /
                ("cup-store-bench-" + std::to_string(::getpid()) + "-" + name)) {
        fs::remove_all(path_);
        fs::create_directories(path_);
    }
    ~ScratchDir() {
        std::error_code ignored;
        fs::remove_all(path_, ignored);
    }
    ScratchDir(const ScratchDir&) = delete;
    ScratchDir& operator=(const ScratchDir&) = delete;
    const fs::path& path() const { return path_; }

private:
    fs::path path_;
};

// The store as shot.acquire uses it (synced), or null with the benchmark marked skipped.
std::unique_ptr<ShotStore> openSyncedStore(const ScratchDir& dir, benchmark::State& state) {
    auto store = ShotStore::open(dir.path(), cup::daemon::StoreOptions{/*sync=*/true});
    if (!store) {
        state.SkipWithError(store.error().message.c_str());
        return nullptr;
    }
    return std::move(*store);
}

std::vector<char> arrayBytes(const ShotRecord& record) {
    std::vector<char> bytes(record.cube->size() * sizeof(float) +
                            record.raw.pixels.size() * sizeof(std::uint16_t));
    std::memcpy(bytes.data(), record.cube->data(), record.cube->size() * sizeof(float));
    std::memcpy(bytes.data() + record.cube->size() * sizeof(float), record.raw.pixels.data(),
                record.raw.pixels.size() * sizeof(std::uint16_t));
    return bytes;
}

void BM_PlainWriteAndFsync(benchmark::State& state) {
    const auto bytes = arrayBytes(cup::test::realisticShot());
    const ScratchDir dir("plain");
    const fs::path file = dir.path() / "arrays.bin";
    for (auto _ : state) {
        const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const bool written =
            fd >= 0 &&
            ::write(fd, bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size()) &&
            ::fsync(fd) == 0;
        if (fd >= 0) ::close(fd);
        if (!written) {
            state.SkipWithError("plain write failed");
            break;
        }
    }
    state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
}
BENCHMARK(BM_PlainWriteAndFsync)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StoreSaveSynced(benchmark::State& state) {
    const ScratchDir dir("save");
    auto store = openSyncedStore(dir, state);
    if (!store) return;
    const ShotRecord record = cup::test::realisticShot();
    for (auto _ : state) {
        state.PauseTiming();
        ShotRecord copy = record;
        state.ResumeTiming();
        auto saved = store->save(std::move(copy));
        if (!saved) {
            state.SkipWithError(saved.error().message.c_str());
            break;
        }
    }
}
BENCHMARK(BM_StoreSaveSynced)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StoreLoad(benchmark::State& state) {
    const ScratchDir dir("load");
    auto store = openSyncedStore(dir, state);
    if (!store) return;
    auto saved = store->save(cup::test::realisticShot());
    if (!saved) {
        state.SkipWithError(saved.error().message.c_str());
        return;
    }
    const std::string id = saved->stem().string();
    for (auto _ : state) {
        auto loaded = store->load(id);
        if (!loaded) {
            state.SkipWithError(loaded.error().message.c_str());
            break;
        }
        benchmark::DoNotOptimize(loaded);
    }
}
BENCHMARK(BM_StoreLoad)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

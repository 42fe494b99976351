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
#include <string>
#include <vector>

#include "shot_fixtures.h"

namespace {

namespace fs = std::filesystem;
using cup::daemon::ShotRecord;
using cup::daemon::ShotStore;

fs::path freshDir(const std::string& name) {
    const fs::path dir =
        fs::temp_directory_path() / ("cup-store-bench-" + std::to_string(::getpid()) + "-" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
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
    const fs::path file = freshDir("plain") / "arrays.bin";
    for (auto _ : state) {
        const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0 ||
            ::write(fd, bytes.data(), bytes.size()) != static_cast<ssize_t>(bytes.size()) ||
            ::fsync(fd) != 0) {
            state.SkipWithError("plain write failed");
        }
        if (fd >= 0) ::close(fd);
    }
    state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
    fs::remove_all(file.parent_path());
}
BENCHMARK(BM_PlainWriteAndFsync)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StoreSaveSynced(benchmark::State& state) {
    const fs::path dir = freshDir("save");
    auto store = ShotStore::open(dir, cup::daemon::StoreOptions{/*sync=*/true});
    if (!store) {
        state.SkipWithError(store.error().message.c_str());
        return;
    }
    const ShotRecord record = cup::test::realisticShot();
    for (auto _ : state) {
        state.PauseTiming();
        ShotRecord copy = record;
        state.ResumeTiming();
        auto saved = (*store)->save(std::move(copy));
        if (!saved) state.SkipWithError(saved.error().message.c_str());
    }
    fs::remove_all(dir);
}
BENCHMARK(BM_StoreSaveSynced)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StoreLoad(benchmark::State& state) {
    const fs::path dir = freshDir("load");
    auto store = ShotStore::open(dir, cup::daemon::StoreOptions{/*sync=*/true});
    if (!store) {
        state.SkipWithError(store.error().message.c_str());
        return;
    }
    auto saved = (*store)->save(cup::test::realisticShot());
    if (!saved) {
        state.SkipWithError(saved.error().message.c_str());
        return;
    }
    const std::string id = saved->stem().string();
    for (auto _ : state) {
        auto loaded = (*store)->load(id);
        if (!loaded) state.SkipWithError(loaded.error().message.c_str());
        benchmark::DoNotOptimize(loaded);
    }
    fs::remove_all(dir);
}
BENCHMARK(BM_StoreLoad)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

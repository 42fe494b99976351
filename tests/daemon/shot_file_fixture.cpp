// Writes what read_shot_files.py checks with h5py and numpy: a shot store under argv[1] holding
// one shot of formulaShot() (id 20261213-120102-0001) and one reconstruction of it, and .npy
// files of each dtype and rank, plus a shot.data-style JSON payload. Exit status 0 on success.
#include <cstdio>
#include <fstream>
#include <string>

#include <cup/daemon/array_encoding.h>
#include <cup/daemon/shot_store.h>

#include "shot_fixtures.h"

namespace {

using namespace cup;

bool writeFile(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    return static_cast<bool>(out);
}

int run(const std::filesystem::path& dir) {
    auto store = daemon::ShotStore::open(dir, daemon::StoreOptions{false});
    if (!store) {
        std::fprintf(stderr, "%s\n", store.error().message.c_str());
        return 1;
    }
    daemon::ShotRecord shot = test::formulaShot();
    shot.shotId = "20261213-120102-0001";
    shot.summary["time"] = "2026-12-13T12:01:02.000Z";
    auto saved = (*store)->save(shot);
    if (!saved) {
        std::fprintf(stderr, "%s\n", saved.error().message.c_str());
        return 1;
    }
    daemon::ShotRecord recon = test::formulaShot();
    recon.reconstruction = {{"algorithm", "gap-tv"}, {"iterations", 40}};
    auto reconSaved = (*store)->saveReconstruction(shot.shotId, recon);
    if (!reconSaved) {
        std::fprintf(stderr, "%s\n", reconSaved.error().message.c_str());
        return 1;
    }

    const auto& cube = *shot.cube;
    const std::vector<std::size_t> cubeShape = {cube.frames(), cube.height(), cube.width()};
    const std::span<const float> cubeValues(cube.data(), cube.size());
    const bool ok =
        writeFile(dir / "raw.npy",
                  daemon::npyBytes({shot.raw.height, shot.raw.width}, shot.raw.pixels)) &&
        writeFile(dir / "mask.npy",
                  daemon::npyBytes({shot.maskHeight, shot.maskWidth}, shot.mask)) &&
        writeFile(dir / "cube.npy", daemon::npyBytes(cubeShape, cubeValues)) &&
        writeFile(dir / "vector.npy",
                  daemon::npyBytes({3}, std::vector<float>{1.5f, -2.0f, 1e-30f})) &&
        writeFile(dir / "scalar.npy", daemon::npyBytes({}, std::vector<float>{7.25f})) &&
        writeFile(dir / "empty.npy", daemon::npyBytes({0, 4}, std::vector<std::uint16_t>{}));
    if (!ok) return 1;
    std::ofstream payload(dir / "payload.json");
    payload << daemon::encodedArray(cubeShape, "float32", "npy",
                                    daemon::npyBytes(cubeShape, cubeValues))
                   .dump();
    return payload ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
        return 2;
    }
    return run(argv[1]);
}

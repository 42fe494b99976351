// The storage folder's private pieces: chunk encoding, shot ids and file names.
#include <chrono>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "chunk_codec.h"
#include "shot_id.h"

namespace cup::daemon::storage {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using namespace std::chrono_literals;

template <typename T>
void expectRoundTrip(const std::vector<T>& values) {
    auto encoded = encodeChunk(values.data(), values.size(), sizeof(T));
    ASSERT_TRUE(encoded) << encoded.error().message;
    auto decoded = decodeChunk(*encoded, values.size(), sizeof(T));
    ASSERT_TRUE(decoded) << decoded.error().message;
    ASSERT_EQ(decoded->size(), values.size() * sizeof(T));
    if (values.empty()) return;  // memcmp of null pointers is undefined, even for 0 bytes
    EXPECT_EQ(std::memcmp(decoded->data(), values.data(), decoded->size()), 0);
}

TEST(ChunkCodec, RoundTripsNoisyAndSmoothDataOfEveryElementSize) {
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0.0f, 1.0f);
    std::vector<float> floats(256 * 256);
    for (auto& f : floats) f = 1.0f + 0.01f * noise(rng);  // noisy mantissa, constant exponent
    expectRoundTrip(floats);
    std::vector<std::uint16_t> shorts(287 * 256);
    for (auto& s : shorts) s = static_cast<std::uint16_t>(100 + rng() % 50);
    expectRoundTrip(shorts);
    std::vector<std::uint8_t> bytes(256 * 256);
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng() & 1);
    expectRoundTrip(bytes);
    std::vector<double> doubles(1000, 3.25);
    expectRoundTrip(doubles);
    expectRoundTrip(std::vector<float>{});
    expectRoundTrip(std::vector<float>{1.0f, 2.0f, 3.0f});
}

TEST(ChunkCodec, CompressesWhatIsCompressible) {
    std::vector<std::uint8_t> mask(256 * 256);
    std::mt19937 rng(2);
    for (auto& m : mask) m = static_cast<std::uint8_t>(rng() & 1);
    auto encoded = encodeChunk(mask.data(), mask.size(), 1);
    ASSERT_TRUE(encoded);
    EXPECT_LT(encoded->size(), mask.size() / 5);  // one bit of information per byte
    std::vector<float> zeros(256 * 256, 0.0f);
    encoded = encodeChunk(zeros.data(), zeros.size(), 4);
    ASSERT_TRUE(encoded);
    EXPECT_LT(encoded->size(), 4096u);
}

TEST(ChunkCodec, ManyChunksOnThreadsEqualOneAtATime) {
    std::vector<float> cube(8 * 64 * 64);
    std::mt19937 rng(9);
    for (auto& v : cube) v = static_cast<float>(rng() % 1000) * 0.001f;
    auto parallel = encodeChunks(cube.data(), 8, 64 * 64, 4, 3);
    ASSERT_TRUE(parallel);
    ASSERT_EQ(parallel->size(), 8u);
    for (std::size_t c = 0; c < 8; ++c) {
        auto single = encodeChunk(cube.data() + c * 64 * 64, 64 * 64, 4);
        ASSERT_TRUE(single);
        EXPECT_EQ((*parallel)[c], *single) << c;
    }
}

TEST(ShotId, ValidIdsAreLettersDigitsDashUnderscore) {
    EXPECT_TRUE(isValidShotId("20261213-120102-0007"));
    EXPECT_TRUE(isValidShotId("dark_run-2"));
    EXPECT_FALSE(isValidShotId(""));
    EXPECT_FALSE(isValidShotId("../etc"));
    EXPECT_FALSE(isValidShotId("a/b"));
    EXPECT_FALSE(isValidShotId("a.b"));
    EXPECT_FALSE(isValidShotId("-lead"));
    EXPECT_FALSE(isValidShotId(std::string(129, 'a')));
}

TEST(ShotId, FileNamesClassify) {
    EXPECT_EQ(classifyFileName("20261213-120102-0007.h5").kind, FileKind::kShot);
    EXPECT_EQ(classifyFileName("20261213-120102-0007.h5").shotId, "20261213-120102-0007");
    const auto recon = classifyFileName("20261213-120102-0007.recon-12.h5");
    EXPECT_EQ(recon.kind, FileKind::kRecon);
    EXPECT_EQ(recon.shotId, "20261213-120102-0007");
    EXPECT_EQ(recon.recon, 12u);
    EXPECT_EQ(classifyFileName("x.h5.tmp").kind, FileKind::kIncomplete);
    EXPECT_EQ(classifyFileName("20261213-120102-0007.montage.png.tmp").kind, FileKind::kOther);
    EXPECT_EQ(classifyFileName("x.recon-0.h5").kind, FileKind::kBadName);
    EXPECT_EQ(classifyFileName("x.recon-.h5").kind, FileKind::kBadName);
    EXPECT_EQ(classifyFileName("x.recon-1a.h5").kind, FileKind::kBadName);
    EXPECT_EQ(classifyFileName("my shot.h5").kind, FileKind::kBadName);
    EXPECT_EQ(classifyFileName("README.md").kind, FileKind::kOther);
    EXPECT_EQ(shotFileName("a"), "a.h5");
    EXPECT_EQ(reconFileName("a", 3), "a.recon-3.h5");
}

std::chrono::system_clock::time_point at(std::time_t seconds) {
    return std::chrono::system_clock::from_time_t(seconds);
}

TEST(ShotId, IdsAreUtcStampsWithASequenceThatSortsByTime) {
    ShotIdGenerator ids;
    const std::time_t t = 1797163262;  // 2026-12-13 12:01:02 UTC
    EXPECT_EQ(ids.next(at(t)), "20261213-120102-0001");
    EXPECT_EQ(ids.next(at(t)), "20261213-120102-0002");
    EXPECT_EQ(ids.next(at(t + 1)), "20261213-120103-0001");
    // The clock steps back: ids still grow.
    const std::string afterStep = ids.next(at(t - 60));
    EXPECT_EQ(afterStep, "20261213-120103-0002");
}

TEST(ShotId, ObservedIdsComeBeforeNewOnes) {
    ShotIdGenerator ids;
    const std::time_t t = 1797163262;
    ids.observe("20261213-120102-0041");
    ids.observe("dark-run");  // not of our form: ignored
    EXPECT_EQ(ids.next(at(t)), "20261213-120102-0042");
}

TEST(ShotId, AFullSecondRunsAhead) {
    ShotIdGenerator ids;
    const std::time_t t = 1797163262;
    ids.observe("20261213-120102-9999");
    EXPECT_EQ(ids.next(at(t)), "20261213-120103-0001");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon::storage

// Word order, scale and the delay conversion, held against values computed by hand.

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include <cup/drivers/delay_line.h>
#include <cup/drivers/stage_register_encoding.h>
#include <cup/drivers/stage_register_map.h>

namespace cup::drivers {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Pair = std::array<std::uint16_t, 2>;

TEST(StageEncoding, WordOrderMatchesHandComputedPairs) {
    EXPECT_EQ(encodeInt32(0x12345678, StageWordOrder::kHighWordFirst), (Pair{0x1234, 0x5678}));
    EXPECT_EQ(encodeInt32(0x12345678, StageWordOrder::kLowWordFirst), (Pair{0x5678, 0x1234}));
    // 100 000 nm = 0x000186A0
    EXPECT_EQ(encodeInt32(100000, StageWordOrder::kHighWordFirst), (Pair{0x0001, 0x86A0}));
    EXPECT_EQ(encodeInt32(100000, StageWordOrder::kLowWordFirst), (Pair{0x86A0, 0x0001}));
    // Two's complement: -2 = 0xFFFFFFFE, -100 000 = 0xFFFE7960
    EXPECT_EQ(encodeInt32(-2, StageWordOrder::kHighWordFirst), (Pair{0xFFFF, 0xFFFE}));
    EXPECT_EQ(encodeInt32(-100000, StageWordOrder::kHighWordFirst), (Pair{0xFFFE, 0x7960}));
    EXPECT_EQ(encodeInt32(-100000, StageWordOrder::kLowWordFirst), (Pair{0x7960, 0xFFFE}));
    EXPECT_EQ(decodeInt32(0xFFFE, 0x7960, StageWordOrder::kHighWordFirst), -100000);
    EXPECT_EQ(decodeInt32(0x7960, 0xFFFE, StageWordOrder::kLowWordFirst), -100000);
    EXPECT_EQ(decodeInt32(0x8000, 0x0000, StageWordOrder::kHighWordFirst),
              std::numeric_limits<std::int32_t>::min());
}

TEST(StageEncoding, RoundTripsBoundariesAndRandomValues) {
    std::mt19937 rng(7);
    std::uniform_int_distribution<std::int32_t> any(std::numeric_limits<std::int32_t>::min(),
                                                    std::numeric_limits<std::int32_t>::max());
    std::vector<std::int32_t> values{0,
                                     1,
                                     -1,
                                     32767,
                                     32768,
                                     -32768,
                                     65535,
                                     65536,
                                     std::numeric_limits<std::int32_t>::min(),
                                     std::numeric_limits<std::int32_t>::max()};
    for (int i = 0; i < 1000; ++i) values.push_back(any(rng));
    for (const auto order : {StageWordOrder::kHighWordFirst, StageWordOrder::kLowWordFirst}) {
        for (const std::int32_t v : values) {
            const auto words = encodeInt32(v, order);
            EXPECT_EQ(decodeInt32(words[0], words[1], order), v) << toString(order);
        }
    }
}

TEST(StageEncoding, WrongWordOrderIsVisibleNotSilent) {
    const auto words = encodeInt32(100000, StageWordOrder::kHighWordFirst);
    EXPECT_NE(decodeInt32(words[0], words[1], StageWordOrder::kLowWordFirst), 100000);
}

TEST(StageEncoding, ParsesConfigNames) {
    EXPECT_EQ(*parseStageWordOrder("abcd"), StageWordOrder::kHighWordFirst);
    EXPECT_EQ(*parseStageWordOrder("low_word_first"), StageWordOrder::kLowWordFirst);
    auto bad = parseStageWordOrder("badc");
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidParams);
}

TEST(StageEncoding, ScaleRoundsToCountsAndBack) {
    const StageScale scale(2.5);  // nm per count
    // 123.4567 µm = 123456.7 nm = 49382.68 counts → 49383 counts = 123.4575 µm
    auto counts = scale.countsFromUm(123.4567, "position_um");
    ASSERT_TRUE(counts);
    EXPECT_EQ(*counts, 49383);
    EXPECT_DOUBLE_EQ(scale.umFromCounts(*counts), 123.4575);
    EXPECT_EQ(*scale.countsFromUm(-10.0, "position_um"), -4000);
    EXPECT_EQ(*StageScale(1.0).countsFromUm16(0.05, "in_position_window_um"), 50);
}

TEST(StageEncoding, ScaleRejectsWhatTheRegisterCannotHoldNamingTheField) {
    const StageScale scale(1.0);
    auto tooFar = scale.countsFromUm(3.0e6, "position_um");  // 3 m = 3e9 nm > 2^31
    ASSERT_FALSE(tooFar);
    EXPECT_EQ(tooFar.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(std::get<std::string>(tooFar.error().data.at("field")), "position_um");
    EXPECT_FALSE(scale.countsFromUm(std::nan(""), "position_um"));
    EXPECT_FALSE(scale.countsFromUm16(70.0, "in_position_window_um"));  // 70000 counts
}

TEST(StageDelay, OneMicrometreIsAbout6Point6713Fs) {
    EXPECT_NEAR(kDelayFsPerStageUm, 6.6713, 1e-4);
    // Double pass, by hand: 2 · 1 µm / 299.792458 µm/ps = 6.67128190 fs
    EXPECT_NEAR(delayFsAtPosition(1.0, 0.0), 2.0 * 1.0 / 299.792458 * 1000.0, 1e-9);
    EXPECT_NEAR(delayFsAtPosition(150.0, 0.0), 1000.69228, 1e-5);
}

TEST(StageDelay, ZeroPositionShiftsAndTheConversionInverts) {
    EXPECT_DOUBLE_EQ(delayFsAtPosition(100.0, 100.0), 0.0);
    EXPECT_NEAR(delayFsAtPosition(90.0, 100.0), -66.7128190, 1e-6);
    for (const double fs : {-1000.0, -6.6713, 0.0, 1.0, 333.3, 5000.0}) {
        EXPECT_NEAR(delayFsAtPosition(positionUmForDelay(fs, 1234.5), 1234.5), fs, 1e-9);
    }
}

TEST(StageRegisterMap, DefaultMapIsValidAndStatusComesInOneBlock) {
    const StageRegisterMap map;
    EXPECT_TRUE(validate(map));
    const RegisterBlock block = statusBlock(map);
    EXPECT_EQ(block.first, 2);
    EXPECT_EQ(block.count, 6);  // status, error, actual (2), target (2)
    EXPECT_EQ(registerSpan(map), 27);
}

TEST(StageRegisterMap, OverlapIsAConfigurationErrorNamingTheEntry) {
    StageRegisterMap map;
    map.targetPosition = 5;  // would share register 5 with the actual position
    auto checked = validate(map);
    ASSERT_FALSE(checked);
    EXPECT_EQ(checked.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(std::get<std::string>(checked.error().data.at("field")),
              "register_map.target_position");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::drivers

#include <gtest/gtest.h>

#include <cup/core/mask.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

TEST(Mask, SplitMix64MatchesPublishedSequence) {
    // Reference values of splitmix64 from seed 0 (Vigna's splitmix64.c): the mask depends only
    // on this integer arithmetic, so it is identical on every machine.
    SplitMix64 g(0);
    EXPECT_EQ(g.next(), 0xE220A8397B1DCDAFULL);
    EXPECT_EQ(g.next(), 0x6E789E6AA1B965F4ULL);
    EXPECT_EQ(g.next(), 0x06C45D188009454FULL);
}

TEST(Mask, SameSeedSameMaskOtherSeedOtherMask) {
    auto a = randomBinaryMask(64, 48, 7);
    auto b = randomBinaryMask(64, 48, 7);
    auto c = randomBinaryMask(64, 48, 8);
    ASSERT_TRUE(a && b && c);
    int same = 0, differ = 0;
    for (std::size_t k = 0; k < a->size(); ++k) {
        ASSERT_TRUE(a->data()[k] == 0.0f || a->data()[k] == 1.0f);
        same += a->data()[k] == b->data()[k];
        differ += a->data()[k] != c->data()[k];
    }
    EXPECT_EQ(same, static_cast<int>(a->size()));
    EXPECT_GT(differ, static_cast<int>(a->size()) / 4);  // independent masks differ in ~1/2
}

TEST(Mask, FillFractionIsHonoured) {
    for (double fill : {0.3, 0.5, 0.8}) {
        auto m = randomBinaryMask(256, 256, 1, fill);
        ASSERT_TRUE(m);
        double on = 0;
        for (std::size_t k = 0; k < m->size(); ++k) on += m->data()[k];
        EXPECT_NEAR(on / static_cast<double>(m->size()), fill, 0.01) << "fill " << fill;
    }
}

TEST(Mask, BadFillIsRejected) {
    auto m = randomBinaryMask(8, 8, 1, 1.5);
    ASSERT_FALSE(m);
    EXPECT_EQ(std::get<std::string>(m.error().data.at("field")), "fill");
    EXPECT_FALSE(randomBinaryMask(8, 8, 1, std::numeric_limits<double>::quiet_NaN()));
    EXPECT_FALSE(randomBinaryMask(0, 8, 1));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core

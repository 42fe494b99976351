#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

#include <cup/core/cube.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

TEST(Cube, FrameMajorRowMajorAndAligned) {
    Cube c(3, 4, 5);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(c.data()) % 64, 0u);
    c.at(2, 1, 3) = 7.0f;
    EXPECT_EQ(c.data()[(2 * 4 + 1) * 5 + 3], 7.0f);
    EXPECT_EQ(c.frame(2)[1 * 5 + 3], 7.0f);
    EXPECT_EQ(c.at(0, 0, 0), 0.0f);  // zero-filled
}

TEST(Cube, CopiesAreDeep) {
    Cube a(1, 2, 2);
    a.fill(1.0f);
    Cube b = a;
    b.at(0, 0, 0) = 5.0f;
    EXPECT_EQ(a.at(0, 0, 0), 1.0f);
}

TEST(Cube, TooLargeIsAnErrorBeforeAllocating) {
    auto huge = Cube::create({1u << 20, 1u << 12, 1u << 12});  // 2^44 floats = 64 TiB
    ASSERT_FALSE(huge);
    EXPECT_EQ(huge.error().code, ErrorCode::kLimitExceeded);
    EXPECT_NE(huge.error().message.find("MiB"), std::string::npos);

    auto overflow = Cube::create({std::numeric_limits<std::size_t>::max() / 2, 4, 4});
    ASSERT_FALSE(overflow);
    EXPECT_EQ(overflow.error().code, ErrorCode::kLimitExceeded);
}

TEST(Cube, LimitIsConfigurable) {
    setAllocationLimitBytes(1000);
    EXPECT_FALSE(Cube::create({1, 16, 16}));  // 1024 bytes
    EXPECT_TRUE(Cube::create({1, 15, 16}));   // 960 bytes
    setAllocationLimitBytes(0);
    EXPECT_TRUE(Cube::create({1, 16, 16}));
}

TEST(Cube, FindsNonFiniteValues) {
    Cube c(1, 3, 3);
    std::size_t bad = 99;
    EXPECT_TRUE(allFinite(c.data(), c.size(), &bad));
    c.at(0, 2, 1) = std::numeric_limits<float>::infinity();
    EXPECT_FALSE(allFinite(c.data(), c.size(), &bad));
    EXPECT_EQ(bad, 7u);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core

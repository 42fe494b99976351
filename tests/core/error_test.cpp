#include <gtest/gtest.h>

#include <cup/core/expected.h>

namespace cup {
namespace {
namespace CUP_TEST_FILE_SCOPE {

Expected<int> half(int v) {
    if (v % 2 != 0) return Error::invalidParams("v", "an even number", std::int64_t{v});
    return v / 2;
}

Status halfTwice(int v) {
    auto once = half(v);
    if (!once) return fail(std::move(once).error());
    CUP_TRY(half(*once));
    return ok();
}

TEST(Error, CodesAreTheApiNumbers) {
    EXPECT_EQ(static_cast<int>(ErrorCode::kInvalidParams), -32602);
    EXPECT_EQ(static_cast<int>(ErrorCode::kDeviceFault), -32002);
    EXPECT_EQ(static_cast<int>(ErrorCode::kLocked), -32050);
    EXPECT_EQ(errorCodeName(ErrorCode::kLimitExceeded), "limit_exceeded");
    EXPECT_EQ(errorCodeName(ErrorCode::kParseError), "parse_error");
}

TEST(Error, InvalidParamsNamesFieldExpectedAndGot) {
    const Error e = Error::invalidParams("tau0_fs", "less than tau", 50.0);
    EXPECT_EQ(e.code, ErrorCode::kInvalidParams);
    EXPECT_EQ(std::get<std::string>(e.data.at("field")), "tau0_fs");
    EXPECT_EQ(std::get<std::string>(e.data.at("expected")), "less than tau");
    EXPECT_DOUBLE_EQ(std::get<double>(e.data.at("got")), 50.0);
    EXPECT_NE(e.message.find("tau0_fs"), std::string::npos);
    EXPECT_NE(e.message.find("50"), std::string::npos);
    EXPECT_NE(e.describe().find("field=tau0_fs"), std::string::npos);
}

TEST(Expected, CarriesValueOrError) {
    auto good = half(8);
    ASSERT_TRUE(good);
    EXPECT_EQ(*good, 4);
    auto bad = half(7);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidParams);
}

TEST(Expected, TryPropagatesTheFirstError) {
    EXPECT_TRUE(halfTwice(8));
    const Status s = halfTwice(6);  // 6 → 3 → odd
    ASSERT_FALSE(s);
    EXPECT_EQ(std::get<std::int64_t>(s.error().data.at("got")), 3);
}

TEST(Error, NonFiniteValuesPrintReadably) {
    EXPECT_EQ(toString(ErrorValue{std::numeric_limits<double>::quiet_NaN()}), "NaN");
    EXPECT_EQ(toString(ErrorValue{-std::numeric_limits<double>::infinity()}), "-Inf");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include <cup/core/cup_operator.h>
#include <cup/core/mask.h>
#include <cup/core/sci_operator.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

void fillRandom(float* p, std::size_t n, unsigned seed) {
    std::mt19937 g(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (std::size_t k = 0; k < n; ++k) p[k] = u(g);
}

double dot(const float* a, const float* b, std::size_t n) {
    double s = 0;
    for (std::size_t k = 0; k < n; ++k) s += double(a[k]) * b[k];
    return s;
}

Image realMask(std::size_t h, std::size_t w, unsigned seed) {
    Image m(h, w);
    fillRandom(m.data(), m.size(), seed);  // real values: a calibrated mask is not binary
    return m;
}

// ⟨A x, y⟩ = ⟨x, Aᵀ y⟩ to 1e-5 relative.
void expectAdjoint(const MeasurementOperator& op, unsigned seed) {
    Cube x = op.makeCube();
    Image y = op.makeMeasurement();
    fillRandom(x.data(), x.size(), seed);
    fillRandom(y.data(), y.size(), seed + 1);
    Image ax = op.makeMeasurement();
    Cube aty = op.makeCube();
    op.forward(x, ax);
    op.adjoint(y, aty);
    const double lhs = dot(ax.data(), y.data(), y.size());
    const double rhs = dot(x.data(), aty.data(), x.size());
    EXPECT_NEAR(lhs, rhs, 1e-5 * std::max(std::abs(lhs), 1.0));

    // adjointAccumulate adds scale·Aᵀy to what is there.
    Cube acc = x;
    op.adjointAccumulate(y, 0.5f, acc);
    for (std::size_t k = 0; k < acc.size(); k += 37) {
        EXPECT_NEAR(acc.data()[k], x.data()[k] + 0.5f * aty.data()[k], 1e-6);
    }
}

TEST(CupOperator, AdjointMatchesForward) {
    unsigned seed = 1;
    for (ShearAxis axis : {ShearAxis::kRows, ShearAxis::kColumns}) {
        for (int shear : {0, 1, 2, 3}) {
            for (std::size_t frames : {1u, 5u, 12u}) {
                auto op = CupOperator::create(realMask(13, 9, seed), {frames, shear, axis});
                ASSERT_TRUE(op);
                SCOPED_TRACE(testing::Message() << "shear " << shear << " frames " << frames
                                                << " axis " << static_cast<int>(axis));
                expectAdjoint(*op, seed++);
            }
        }
    }
}

TEST(SciOperator, AdjointMatchesForward) {
    Cube masks(6, 11, 7);
    fillRandom(masks.data(), masks.size(), 5);
    auto op = SciOperator::create(masks);
    ASSERT_TRUE(op);
    expectAdjoint(*op, 9);
}

// Columns of A by applying it to unit vectors; then (A Aᵀ)_rr = Σ_c A_rc².
void expectDiagonalMatchesExplicit(const MeasurementOperator& op) {
    const std::size_t n = op.cubeShape().size();
    const std::size_t m = op.measurementHeight() * op.measurementWidth();
    std::vector<double> diag(m, 0.0);
    Cube e = op.makeCube();
    Image column = op.makeMeasurement();
    for (std::size_t c = 0; c < n; ++c) {
        e.data()[c] = 1.0f;
        op.forward(e, column);
        e.data()[c] = 0.0f;
        for (std::size_t r = 0; r < m; ++r) diag[r] += double(column.data()[r]) * column.data()[r];
    }
    for (std::size_t r = 0; r < m; ++r) EXPECT_NEAR(op.diagAAt().data()[r], diag[r], 1e-5);
}

TEST(CupOperator, DiagonalOfAAtEqualsExplicitProduct) {
    for (int shear : {0, 1, 2}) {
        auto rows = CupOperator::create(realMask(6, 5, 3), {4, shear, ShearAxis::kRows});
        auto cols = CupOperator::create(realMask(6, 5, 4), {4, shear, ShearAxis::kColumns});
        ASSERT_TRUE(rows && cols);
        expectDiagonalMatchesExplicit(*rows);
        expectDiagonalMatchesExplicit(*cols);
    }
}

TEST(SciOperator, DiagonalOfAAtEqualsExplicitProduct) {
    Cube masks(3, 4, 5);
    fillRandom(masks.data(), masks.size(), 8);
    auto op = SciOperator::create(masks);
    ASSERT_TRUE(op);
    expectDiagonalMatchesExplicit(*op);
}

TEST(CupOperator, ShearDirectionAndSignOnAHandMadeExample) {
    // 4×4 mask, 3 frames, shear 1 row per frame: frame t lands t rows lower, so the measurement
    // is 6×4 and y(i + t, j) = Σ_t M(i, j) x(t, i, j).
    Image mask(4, 4);
    mask.fill(1.0f);
    mask.at(0, 0) = 0.0f;  // one dark mirror, seen by every frame at its own row
    Cube x(3, 4, 4);
    x.at(0, 0, 1) = 1.0f;   // frame 0, row 0 → measurement row 0
    x.at(1, 0, 1) = 10.0f;  // frame 1, row 0 → row 1
    x.at(2, 3, 2) = 100.0f; // frame 2, row 3 → row 5 (the last)
    x.at(2, 0, 0) = 1000.0f; // behind the dark mirror: never seen
    auto op = CupOperator::create(mask, {3, 1, ShearAxis::kRows});
    ASSERT_TRUE(op);
    ASSERT_EQ(op->measurementHeight(), 6u);
    ASSERT_EQ(op->measurementWidth(), 4u);
    Image y = op->makeMeasurement();
    op->forward(x, y);
    Image expected(6, 4);
    expected.at(0, 1) = 1.0f;
    expected.at(1, 1) = 10.0f;
    expected.at(5, 2) = 100.0f;
    for (std::size_t i = 0; i < 6; ++i) {
        for (std::size_t j = 0; j < 4; ++j) EXPECT_EQ(y.at(i, j), expected.at(i, j)) << i << "," << j;
    }
    // diag: row r of the measurement is reached by frames t with 0 ≤ r − t < 4.
    EXPECT_EQ(op->diagAAt().at(0, 1), 1.0f);  // only frame 0
    EXPECT_EQ(op->diagAAt().at(2, 1), 3.0f);  // frames 0, 1, 2
    EXPECT_EQ(op->diagAAt().at(2, 0), 2.0f);  // frame 2 sees the dark mirror here
    EXPECT_EQ(op->diagAAt().at(5, 3), 1.0f);

    // Along columns the shift is to the right.
    auto cols = CupOperator::create(mask, {3, 1, ShearAxis::kColumns});
    ASSERT_TRUE(cols);
    Image yc = cols->makeMeasurement();
    ASSERT_EQ(yc.width(), 6u);
    cols->forward(x, yc);
    EXPECT_EQ(yc.at(0, 1), 1.0f);
    EXPECT_EQ(yc.at(0, 2), 10.0f);
    EXPECT_EQ(yc.at(3, 4), 100.0f);
}

TEST(CupOperator, BadGeometryIsRejected) {
    EXPECT_FALSE(CupOperator::create(Image(), {4, 1, ShearAxis::kRows}));
    EXPECT_FALSE(CupOperator::create(Image(4, 4), {0, 1, ShearAxis::kRows}));
    auto negative = CupOperator::create(Image(4, 4), {4, -1, ShearAxis::kRows});
    ASSERT_FALSE(negative);
    EXPECT_EQ(std::get<std::string>(negative.error().data.at("field")), "shear_px_per_frame");
    Image nanMask(4, 4);
    nanMask.at(1, 1) = std::numeric_limits<float>::quiet_NaN();
    EXPECT_FALSE(CupOperator::create(nanMask, {4, 1, ShearAxis::kRows}));
}

TEST(CupOperator, SameSeedSameMeasurement) {
    // A mask from a seed is enough to regenerate the operator bit for bit.
    auto a = CupOperator::create(*randomBinaryMask(32, 32, 3), {8, 1, ShearAxis::kRows});
    auto b = CupOperator::create(*randomBinaryMask(32, 32, 3), {8, 1, ShearAxis::kRows});
    Cube x = a->makeCube();
    fillRandom(x.data(), x.size(), 2);
    Image ya = a->makeMeasurement(), yb = b->makeMeasurement();
    a->forward(x, ya);
    b->forward(x, yb);
    for (std::size_t k = 0; k < ya.size(); ++k) ASSERT_EQ(ya.data()[k], yb.data()[k]);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core

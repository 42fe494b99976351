// The dihedral views (against the mirror and transpose formulas written out) and the denoiser
// that cycles through them (against a recording inner denoiser).
#include <cup/core/view_cycling_denoiser.h>
#include <gtest/gtest.h>

#include <memory>
#include <vector>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// Distinct values everywhere, so any misplaced pixel shows.
Cube numbered(std::size_t frames, std::size_t h, std::size_t w) {
    Cube x(frames, h, w);
    for (std::size_t k = 0; k < x.size(); ++k) x.data()[k] = static_cast<float>(k);
    return x;
}

// Pixel (i, j) of frame b of `view` of `x`, straight from the definition: mirror columns
// (bit 0), mirror rows (bit 1), transpose first (bit 2).
float expectedViewPixel(const Cube& x, int view, std::size_t b, std::size_t i, std::size_t j) {
    const bool transposed = (view & 4) != 0;
    const std::size_t vh = transposed ? x.width() : x.height();
    const std::size_t vw = transposed ? x.height() : x.width();
    const std::size_t r = (view & 2) ? vh - 1 - i : i;
    const std::size_t c = (view & 1) ? vw - 1 - j : j;
    return transposed ? x.at(b, c, r) : x.at(b, r, c);
}

TEST(DihedralViews, EachViewIsTheMirrorOrTransposeItsBitsName) {
    const Cube x = numbered(2, 5, 7);
    for (int view = 0; view < kDihedralViews; ++view) {
        Cube v;
        toView(x, view, v);
        const bool transposed = (view & 4) != 0;
        ASSERT_EQ(v.frames(), 2u);
        ASSERT_EQ(v.height(), transposed ? 7u : 5u) << view;
        ASSERT_EQ(v.width(), transposed ? 5u : 7u) << view;
        for (std::size_t b = 0; b < v.frames(); ++b) {
            for (std::size_t i = 0; i < v.height(); ++i) {
                for (std::size_t j = 0; j < v.width(); ++j) {
                    ASSERT_EQ(v.at(b, i, j), expectedViewPixel(x, view, b, i, j))
                        << "view " << view << " at " << b << "," << i << "," << j;
                }
            }
        }
    }
}

TEST(DihedralViews, FromViewUndoesToViewAndTheEightViewsDiffer) {
    const Cube x = numbered(3, 4, 6);
    std::vector<Cube> views(kDihedralViews);
    for (int view = 0; view < kDihedralViews; ++view) {
        toView(x, view, views[static_cast<std::size_t>(view)]);
        Cube back(x.shape());
        fromView(views[static_cast<std::size_t>(view)], view, back);
        for (std::size_t k = 0; k < x.size(); ++k) ASSERT_EQ(back.data()[k], x.data()[k]) << view;
    }
    for (int a = 0; a < kDihedralViews; ++a) {
        for (int b = a + 1; b < kDihedralViews; ++b) {
            const Cube& va = views[static_cast<std::size_t>(a)];
            const Cube& vb = views[static_cast<std::size_t>(b)];
            bool same = va.shape() == vb.shape();
            for (std::size_t k = 0; same && k < va.size(); ++k) same = va.data()[k] == vb.data()[k];
            EXPECT_FALSE(same) << "views " << a << " and " << b;
        }
    }
}

// Keeps a copy of every cube it is given and writes each pixel's row index into it: mapped
// back, row i of view `v` lands where the view's formula says.
class RecordingDenoiser final : public Denoiser {
public:
    explicit RecordingDenoiser(std::vector<Cube>* seen, int* starts)
        : seen_(seen), starts_(starts) {}
    std::string name() const override { return "recording"; }
    void startSolve() override { ++*starts_; }
    Status denoise(Cube& x, float) override {
        seen_->push_back(x);
        for (std::size_t b = 0; b < x.frames(); ++b) {
            for (std::size_t i = 0; i < x.height(); ++i) {
                for (std::size_t j = 0; j < x.width(); ++j) x.at(b, i, j) = float(i);
            }
        }
        return ok();
    }

private:
    std::vector<Cube>* seen_;
    int* starts_;
};

TEST(ViewCyclingDenoiser, CallKDenoisesTheKthViewAndMapsTheResultBack) {
    std::vector<Cube> seen;
    int starts = 0;
    ViewCyclingDenoiser cycling(std::make_unique<RecordingDenoiser>(&seen, &starts));
    EXPECT_EQ(cycling.name(), "recording");
    const Cube x = numbered(2, 5, 7);
    for (int call = 0; call < kDihedralViews + 2; ++call) {
        const int view = call % kDihedralViews;
        EXPECT_EQ(cycling.nextView(), view);
        Cube work = x;
        ASSERT_TRUE(cycling.denoise(work, 0.1f).hasValue());
        ASSERT_EQ(seen.size(), static_cast<std::size_t>(call + 1));
        Cube wanted;
        toView(x, view, wanted);
        ASSERT_EQ(seen.back().shape(), wanted.shape()) << call;
        for (std::size_t k = 0; k < wanted.size(); ++k) {
            ASSERT_EQ(seen.back().data()[k], wanted.data()[k]) << "call " << call;
        }
        // The inner result (each pixel its row in the view) comes back in x's orientation:
        // the view's row of (i, j) is j or i (transposed or not), mirrored by bit 1.
        ASSERT_EQ(work.shape(), x.shape());
        const std::size_t viewRows = (view & 4) ? x.width() : x.height();
        for (std::size_t i = 0; i < x.height(); ++i) {
            for (std::size_t j = 0; j < x.width(); ++j) {
                const std::size_t row = (view & 4) ? j : i;
                const std::size_t want = (view & 2) ? viewRows - 1 - row : row;
                ASSERT_EQ(work.at(1, i, j), float(want)) << "view " << view;
            }
        }
    }
}

TEST(ViewCyclingDenoiser, StartSolveRestartsAtTheIdentityAndReachesTheInnerDenoiser) {
    std::vector<Cube> seen;
    int starts = 0;
    ViewCyclingDenoiser cycling(std::make_unique<RecordingDenoiser>(&seen, &starts));
    Cube work = numbered(1, 3, 4);
    ASSERT_TRUE(cycling.denoise(work, 0.1f).hasValue());
    ASSERT_TRUE(cycling.denoise(work, 0.1f).hasValue());
    EXPECT_EQ(cycling.nextView(), 2);
    cycling.startSolve();
    EXPECT_EQ(cycling.nextView(), 0);
    EXPECT_EQ(starts, 1);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core

#pragma once
// A geometric self-ensemble spread over PnP's iterations: call k denoises every frame in the
// k-th of the 8 dihedral views (flips and transposes) and maps the result back. A small CNN's
// artefacts depend on orientation; a plain ensemble averages 8 views per call (8× the time),
// while PnP's many calls average them for free. On the SCI benchmark this gave the same PSNR as
// the 8-view ensemble at 1× the time (README, "Learned denoiser").

#include <cup/core/denoiser.h>

#include <memory>

namespace cup::core {

// One of the 8 symmetries of the square: bit 0 mirrors columns, bit 1 mirrors rows, bit 2
// transposes (applied first). Each is a bijection of pixels, inverted by `fromView`.
inline constexpr int kDihedralViews = 8;
// `view` of every frame of `x`; `out` takes the view's shape (transposed: width × height).
void toView(const Cube& x, int view, Cube& out);
// The inverse: `x` (already of the original shape) from its `view`.
void fromView(const Cube& viewed, int view, Cube& x);

class ViewCyclingDenoiser final : public Denoiser {
public:
    explicit ViewCyclingDenoiser(std::unique_ptr<Denoiser> inner);

    std::string name() const override { return inner_->name(); }
    // Restarts the cycle at the identity view, so a solve does not depend on earlier ones.
    void startSolve() override;
    Status denoise(Cube& x, float strength) override;

    // The view the next call uses.
    int nextView() const { return next_; }

private:
    std::unique_ptr<Denoiser> inner_;
    int next_ = 0;
    Cube scratch_;
};

}  // namespace cup::core

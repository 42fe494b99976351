#pragma once
// A frame-wise denoiser followed by a 3-D TV step over (frame, row, column). A 2-D CNN sees each
// frame alone, so nothing in PnP-FFDNet uses that consecutive frames of a video are nearly the
// same; a light spatio-temporal TV after every CNN call adds that prior. Its weight follows the
// call's σ (`ratio` × σ), so it fades with PnP's schedule as the CNN's does.
//
// On the SCI benchmark this gains 0.9–1.8 dB over the CNN alone (README, "Learned denoiser");
// on light springs it smooths the petals' rotation across frames and biases the
// reconstruction route's Ω, so the daemon does not use it.

#include <cup/core/denoiser.h>
#include <cup/core/tv_denoiser.h>

#include <memory>

namespace cup::core {

class JointTvDenoiser final : public Denoiser {
public:
    // `ratio` > 0: the TV weight per unit of σ. `tvIterations`: Chambolle iterations per call.
    JointTvDenoiser(std::unique_ptr<Denoiser> inner, double ratio, int tvIterations);

    std::string name() const override { return inner_->name() + "+tv3d"; }
    void startSolve() override { inner_->startSolve(); }
    Status denoise(Cube& x, float strength) override;

private:
    std::unique_ptr<Denoiser> inner_;
    TvDenoiser tv_;
    double ratio_;
};

}  // namespace cup::core

// The frame-wise denoiser followed by 3-D TV (joint_tv_denoiser.h).
#include <cup/core/joint_tv_denoiser.h>

namespace cup::core {

namespace {

TvOptions volumeTv(int iterations) {
    TvOptions options;
    options.iterations = iterations;
    options.mode = TvMode::kVolume3D;
    return options;
}

}  // namespace

JointTvDenoiser::JointTvDenoiser(std::unique_ptr<Denoiser> inner, double ratio, int tvIterations)
    : inner_(std::move(inner)), tv_(volumeTv(tvIterations)), ratio_(ratio) {}

Status JointTvDenoiser::denoise(Cube& x, float strength) {
    CUP_TRY(inner_->denoise(x, strength));
    return tv_.denoise(x, static_cast<float>(ratio_ * strength));
}

}  // namespace cup::core

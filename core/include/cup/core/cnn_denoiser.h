#pragma once
// The learned FFDNet-style denoiser (scripts/train_denoiser/) run through OpenCV DNN. The ONNX
// export has static 1×1×T×T inputs `image` and `sigma` (OpenCV 4.6 loads only static shapes),
// so every frame is denoised in T×T tiles: smaller frames are mirrored out to T, larger ones
// cut into overlapping tiles whose seams lie farther from any tile edge than the network sees,
// which makes the tiled result the same as one run over the whole frame.

#include <cup/core/denoiser.h>

#include <filesystem>
#include <memory>
#include <string>

namespace cup::core {

struct CnnDenoiserOptions {
    std::filesystem::path model;  // empty: defaultCnnModelPath()
    int tile = 256;               // the export's T (ffdnet-gray.json: "tile")
    int overlap = 64;             // between neighbouring tiles; ≥ twice the receptive radius
    int threads = 0;              // OpenCV's threads per forward; 0 = OpenMP's thread count
};

// $CUP_FFDNET_MODEL if set, else the source tree's core/models/ffdnet-gray.onnx.
std::filesystem::path defaultCnnModelPath();
// What re-creates the committed model (for error messages and help).
const char* cnnModelRecipe();

class CnnDenoiser final : public Denoiser {
public:
    // A missing or unreadable model is a not_found / invalid_params Error naming the file and
    // the command that re-creates it.
    static Expected<std::unique_ptr<CnnDenoiser>> load(CnnDenoiserOptions options = {});
    ~CnnDenoiser() override;

    std::string name() const override { return "ffdnet"; }
    // `strength` is the noise level σ in the cube's units (the model was trained on [0, 1]
    // images with σ up to 55/255); must be ≥ 0 and finite.
    Status denoise(Cube& x, float strength) override;

    const CnnDenoiserOptions& options() const { return options_; }

private:
    struct Impl;
    CnnDenoiser(CnnDenoiserOptions options, std::unique_ptr<Impl> impl);
    CnnDenoiserOptions options_;
    std::unique_ptr<Impl> impl_;
};

}  // namespace cup::core

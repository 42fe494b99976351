// Where the committed model is found: an override for installs and tests, else the source
// tree (CUP_MODELS_DIR is defined for this file only, by core/CMakeLists.txt).
#include <cup/core/cnn_denoiser.h>

#include <cstdlib>

#ifndef CUP_MODELS_DIR
#error "CUP_MODELS_DIR must name the folder holding ffdnet-gray.onnx"
#endif

namespace cup::core {

std::filesystem::path defaultCnnModelPath() {
    if (const char* env = std::getenv("CUP_FFDNET_MODEL"); env != nullptr && *env != '\0') {
        return env;
    }
    return std::filesystem::path(CUP_MODELS_DIR) / "ffdnet-gray.onnx";
}

const char* cnnModelRecipe() {
    return "/usr/bin/python3 scripts/train_denoiser/train.py --out core/models "
           "(in the source tree; see core/models/ffdnet-gray.json), or set CUP_FFDNET_MODEL to "
           "a copy";
}

}  // namespace cup::core

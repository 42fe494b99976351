// FFDNet inference through OpenCV DNN, tile by tile (see cnn_denoiser.h for why tiles).
#include <cup/core/cnn_denoiser.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/dnn.hpp>
#include <system_error>

#include "tile_plan.h"

namespace cup::core {

namespace {

std::string recipeHint() { return std::string("re-create it with ") + cnnModelRecipe(); }

// OpenCV prints its own [ERROR] lines before throwing; the caller gets a cup::Error instead.
class QuietOpenCv {
public:
    QuietOpenCv()
        : previous_(cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT)) {}
    ~QuietOpenCv() { cv::utils::logging::setLogLevel(previous_); }
    QuietOpenCv(const QuietOpenCv&) = delete;
    QuietOpenCv& operator=(const QuietOpenCv&) = delete;

private:
    cv::utils::logging::LogLevel previous_;
};

}  // namespace

struct CnnDenoiser::Impl {
    cv::dnn::Net net;
    cv::Mat image;  // 1×1×T×T input blob
    cv::Mat sigma;  // 1×1×T×T, filled with the current σ
    float sigmaValue = std::nanf("");
    cv::Mat padded;  // the frame mirrored out to even sides ≥ T
    cv::Mat result;  // the denoised padded frame

    Status forward(const std::filesystem::path& model) {
        try {
            QuietOpenCv quiet;
            net.setInput(image, "image");
            net.setInput(sigma, "sigma");
            cv::Mat out = net.forward();
            if (out.total() != image.total() || out.type() != CV_32F) {
                return Error::invalidParams(
                    "model", "a model whose output is one T×T tile", model.string(),
                    "the FFDNet model '" + model.string() +
                        "' gives an output of another size: " + recipeHint());
            }
            std::memcpy(image.ptr<float>(), out.ptr<float>(), image.total() * sizeof(float));
        } catch (const cv::Exception& e) {
            return Error::invalidParams(
                "model", "an FFDNet export with 1×1×T×T inputs image and sigma", model.string(),
                "the FFDNet model '" + model.string() + "' failed to run (" + e.msg +
                    "): " + recipeHint());
        }
        return ok();
    }
};

CnnDenoiser::CnnDenoiser(CnnDenoiserOptions options, std::unique_ptr<Impl> impl)
    : options_(std::move(options)), impl_(std::move(impl)) {}

CnnDenoiser::~CnnDenoiser() = default;

Expected<std::unique_ptr<CnnDenoiser>> CnnDenoiser::load(CnnDenoiserOptions options) {
    if (options.model.empty()) options.model = defaultCnnModelPath();
    if (options.tile < 16 || options.tile % 2 != 0 || options.tile > 8192) {
        return Error::invalidParams("tile", "an even tile size from 16 to 8192 pixels",
                                    static_cast<std::int64_t>(options.tile));
    }
    if (options.overlap < 0 || options.overlap % 2 != 0 || options.overlap >= options.tile) {
        return Error::invalidParams("overlap", "an even overlap from 0 to below the tile size",
                                    static_cast<std::int64_t>(options.overlap));
    }
    if (options.threads < 0) {
        return Error::invalidParams("threads", "0 (OpenMP's count) or more",
                                    static_cast<std::int64_t>(options.threads));
    }
    const std::string file = options.model.string();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(options.model, ec)) {
        return Error::notFound(
            "model", "the FFDNet model file '" + file + "' does not exist: " + recipeHint());
    }
    if (!std::ifstream(options.model, std::ios::binary)) {
        return Error::notFound(
            "model", "the FFDNet model file '" + file + "' cannot be read: " + recipeHint());
    }
    auto impl = std::make_unique<Impl>();
    try {
        QuietOpenCv quiet;
        impl->net = cv::dnn::readNetFromONNX(file);
    } catch (const cv::Exception& e) {
        return Error::invalidParams("model", "an ONNX file written by scripts/train_denoiser", file,
                                    "the FFDNet model '" + file +
                                        "' is not a loadable ONNX model (" + e.msg +
                                        "): " + recipeHint());
    }
    if (impl->net.empty()) {
        return Error::invalidParams(
            "model", "an ONNX file written by scripts/train_denoiser", file,
            "the FFDNet model '" + file + "' holds no network: " + recipeHint());
    }
    impl->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    impl->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    const int shape[] = {1, 1, options.tile, options.tile};
    impl->image.create(4, shape, CV_32F);
    impl->sigma.create(4, shape, CV_32F);
    impl->image.setTo(0.0f);
    impl->sigma.setTo(0.0f);
    impl->sigmaValue = 0.0f;
    // One run now: a model exported at another tile size fails here, not mid-solve.
    CUP_TRY(impl->forward(options.model));
    return std::unique_ptr<CnnDenoiser>(new CnnDenoiser(std::move(options), std::move(impl)));
}

Status CnnDenoiser::denoise(Cube& x, float strength) {
    if (!std::isfinite(strength) || strength < 0.0f) {
        return Error::invalidParams("sigma", "a finite noise level ≥ 0", strength);
    }
    if (x.size() == 0) return ok();
    Impl& m = *impl_;
    cv::setNumThreads(options_.threads > 0 ? options_.threads : omp_get_max_threads());
    if (strength != m.sigmaValue) {
        m.sigma.setTo(strength);
        m.sigmaValue = strength;
    }
    const int tile = options_.tile;
    const int h = static_cast<int>(x.height());
    const int w = static_cast<int>(x.width());
    // Even sides, at least one tile: mirror the frame out at the bottom and right.
    const int hp = std::max(tile, h + (h & 1));
    const int wp = std::max(tile, w + (w & 1));
    const auto rows =
        detail::planTiles(static_cast<std::size_t>(hp), static_cast<std::size_t>(tile),
                          static_cast<std::size_t>(options_.overlap));
    const auto cols =
        detail::planTiles(static_cast<std::size_t>(wp), static_cast<std::size_t>(tile),
                          static_cast<std::size_t>(options_.overlap));
    m.result.create(hp, wp, CV_32F);
    cv::Mat tileIn(tile, tile, CV_32F, m.image.ptr<float>());  // a 2-D view of the blob
    for (std::size_t b = 0; b < x.frames(); ++b) {
        cv::Mat frame(h, w, CV_32F, x.frame(b));
        cv::copyMakeBorder(frame, m.padded, 0, hp - h, 0, wp - w, cv::BORDER_REFLECT_101);
        for (const auto& r : rows) {
            for (const auto& c : cols) {
                const cv::Rect source(static_cast<int>(c.origin), static_cast<int>(r.origin), tile,
                                      tile);
                m.padded(source).copyTo(tileIn);
                CUP_TRY(m.forward(options_.model));
                const cv::Rect keep(static_cast<int>(c.keepBegin), static_cast<int>(r.keepBegin),
                                    static_cast<int>(c.keepEnd - c.keepBegin),
                                    static_cast<int>(r.keepEnd - r.keepBegin));
                const cv::Rect within(keep.x - source.x, keep.y - source.y, keep.width,
                                      keep.height);
                tileIn(within).copyTo(m.result(keep));
            }
        }
        m.result(cv::Rect(0, 0, w, h)).copyTo(frame);
    }
    return ok();
}

}  // namespace cup::core

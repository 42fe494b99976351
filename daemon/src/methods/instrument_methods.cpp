// source.*, stage.*, dmd.*, camera.*: the instruments in the lab's own terms. Whatever moves
// or reconfigures an instrument runs as a job, so that it can never interleave with a shot.
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include <cup/core/mask.h>
#include <cup/core/units.h>
#include <cup/daemon/app.h>
#include <cup/drivers/dmd_pattern.h>

#include "../shot/acquisition.h"

namespace cup::daemon {

namespace s = proto::schema;
using proto::Params;
using proto::Role;

namespace {

Json stageJson(const drivers::StageStatus& st) {
    return {{"position_um", st.positionUm},
            {"delay_fs", st.delayFs},
            {"zero_position_um", st.zeroPositionUm},
            {"target_um", st.targetUm},
            {"moving", st.moving},
            {"homed", st.homed},
            {"in_position", st.inPosition},
            {"error", st.error},
            {"error_code", st.errorCode}};
}

// A mask image file under the data dir: PNG (or anything OpenCV reads), non-zero = on.
Expected<core::Image> readMaskFile(const std::filesystem::path& dataDir, const std::string& file,
                                   std::size_t height, std::size_t width) {
    namespace fs = std::filesystem;
    const fs::path base = fs::weakly_canonical(dataDir);
    const fs::path path = fs::weakly_canonical(base / file);
    const auto rel = path.lexically_relative(base);
    if (rel.empty() || *rel.begin() == "..") {
        return Error::invalidParams("file", "a path under the data dir " + base.string(), file);
    }
    if (!fs::exists(path)) {
        return Error::notFound("file", "no mask file " + path.string() +
                                           " (put a PNG under the data dir and name it relative to it)");
    }
    cv::Mat image = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
    if (image.empty()) {
        return Error::invalidParams("file", "an image file OpenCV can read (PNG)", file,
                                    "cannot read " + path.string() + " as an image");
    }
    if (static_cast<std::size_t>(image.rows) != height || static_cast<std::size_t>(image.cols) != width) {
        return Error::invalidParams("file",
                                    "a " + std::to_string(height) + "×" + std::to_string(width) +
                                        " image (the mask size)",
                                    std::to_string(image.rows) + "×" + std::to_string(image.cols));
    }
    core::Image mask(height, width);
    for (int i = 0; i < image.rows; ++i) {
        for (int j = 0; j < image.cols; ++j) {
            mask.at(static_cast<std::size_t>(i), static_cast<std::size_t>(j)) =
                image.at<std::uint8_t>(i, j) != 0 ? 1.0f : 0.0f;
        }
    }
    return mask;
}

}  // namespace

void App::registerInstrumentMethods() {
    // Source.
    const std::vector<proto::ParamSpec> sourceParams{
        {"l1", s::integer(-20, 20), false, "topological charge of arm 1"},
        {"l2", s::integer(-20, 20), false, "topological charge of arm 2"},
        {"tau_ps", s::number(0, 1e6), false, "chirped pulse width (intensity FWHM)"},
        {"tau0_fs", s::number(0, 1e9), false, "transform-limited width"},
        {"wavelength_nm", s::number(100, 20000), false, "centre wavelength"},
        {"beam_radius_um", s::number(0, 1e6), false, "beam radius (null: default)"}};
    methods_.add({"source.get", Role::kObserver, "The light-spring source analysis assumes", {},
                  s::object()},
                 [this](CallContext&, const Params&) -> Expected<Json> {
                     return lab_->source().toJson();
                 });
    methods_.add({"source.configure", Role::kOperator,
                  "Change the source description (in the simulated lab also the scene)",
                  sourceParams, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     // A job: the check that nothing runs and the change are one step (a shot
                     // cannot start between them), and the simulated scene changes with it.
                     Json raw = p.raw();
                     return runJob(ctx, "source.configure", raw, true, [this, raw](JobContext&) -> Expected<Json> {
                         auto updated = lab_->configureSource(raw);
                         if (!updated) return fail(std::move(updated).error());
                         return updated->toJson();
                     });
                 });

    // Stage.
    methods_.add({"stage.get", Role::kObserver, "Where the delay stage is", {}, s::object()},
                 [this](CallContext& ctx, const Params&) -> Expected<Json> {
                     return readInstrument(ctx, "stage.get", [this]() -> Expected<Json> {
                         auto stage = lab_->device("stage", true);
                         if (!stage) return fail(std::move(stage).error());
                         auto st = lab_->stage()->status();
                         if (!st) return fail(std::move(st).error());
                         return stageJson(*st);
                     });
                 });
    methods_.add({"stage.move", Role::kOperator, "Move the stage to a delay or a position",
                  {{"delay_fs", s::number(-1e7, 1e7), false, "the delay to set"},
                   {"position_um", s::number(-1e6, 1e6), false, "or the position"},
                   {"wait", s::boolean(), false, "wait until in position (default true)"}},
                  s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     if (p.has("delay_fs") == p.has("position_um")) {
                         return Error::invalidParams("delay_fs", "exactly one of delay_fs and position_um",
                                                     std::string(p.has("delay_fs") ? "both" : "neither"));
                     }
                     const bool wait = p.value("wait", true);
                     auto raw = p.raw();
                     return runJob(ctx, "stage.move", raw, true, [this, raw, wait](JobContext&) -> Expected<Json> {
                         CUP_TRY(acquisition_->ensureReady("stage"));
                         auto st = raw.contains("delay_fs")
                                       ? lab_->stage()->moveToDelay(raw["delay_fs"].get<double>(), wait)
                                       : lab_->stage()->moveTo(raw["position_um"].get<double>(), wait);
                         if (!st) return fail(std::move(st).error());
                         return stageJson(*st);
                     });
                 });
    methods_.add({"stage.home", Role::kOperator, "Home the stage", {}, s::object()},
                 [this](CallContext& ctx, const Params&) -> Expected<Json> {
                     return runJob(ctx, "stage.home", Json::object(), true, [this](JobContext&) -> Expected<Json> {
                         CUP_TRY(acquisition_->ensureReady("stage"));
                         auto st = lab_->stage()->home(true);
                         if (!st) return fail(std::move(st).error());
                         return stageJson(*st);
                     });
                 });
    methods_.add({"stage.stop", Role::kOperator, "Stop the stage now", {}, s::object()},
                 [this](CallContext&, const Params&) -> Expected<Json> {
                     // Not a job: stopping must work while a move is in progress.
                     auto stage = lab_->device("stage", true);
                     if (!stage) return fail(std::move(stage).error());
                     auto st = lab_->stage()->stop();
                     if (!st) return fail(std::move(st).error());
                     return stageJson(*st);
                 });
    methods_.add({"stage.set_zero", Role::kOperator,
                  "Declare where δt = 0 is (default: the current position)",
                  {{"position_um", s::number(-1e6, 1e6), false, "the zero position"}}, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     CUP_TRY(lab_->device("stage", true));
                     std::optional<double> at;
                     if (p.has("position_um")) at = p.at("position_um").get<double>();
                     // A job: a sweep's delays are relative to the zero, which must not move
                     // under it.
                     return runJob(ctx, "stage.set_zero", p.raw(), true, [this, at](JobContext&) -> Expected<Json> {
                         auto stage = lab_->device("stage", true);
                         if (!stage) return fail(std::move(stage).error());
                         auto st = lab_->stage()->setZero(at);
                         if (!st) return fail(std::move(st).error());
                         return stageJson(*st);
                     });
                 });

    // DMD.
    auto dmdJson = [this]() -> Expected<Json> {
        auto dmd = lab_->device("dmd");
        if (!dmd) return fail(std::move(dmd).error());
        const auto info = lab_->dmd()->mask();
        Json j{{"width", lab_->geometry().width},
               {"height", lab_->geometry().height},
               {"seed", nullptr},
               {"fill", nullptr},
               {"mask_sha256", nullptr},
               {"displaying", false},
               {"state", drivers::toString(lab_->dmd()->state())}};
        if (info) {
            j["width"] = info->width;
            j["height"] = info->height;
            j["seed"] = info->seed ? Json(*info->seed) : Json(nullptr);
            j["fill"] = info->fill ? Json(*info->fill) : Json(nullptr);
            j["mask_sha256"] = info->sha256;
            j["displaying"] = info->displaying;
            j["origin"] = {info->origin.row, info->origin.column};
            j["upload_seconds"] = info->upload.seconds;
        }
        return j;
    };
    methods_.add({"dmd.get", Role::kObserver, "The pattern on the DMD", {}, s::object()},
                 [dmdJson](CallContext&, const Params&) -> Expected<Json> { return dmdJson(); });
    methods_.add({"dmd.load_mask", Role::kOperator,
                  "Show a pseudo-random mask (seed, fill) or a mask image file from the data dir",
                  {{"seed", s::integer(0, 4294967295.0), false, "mask seed"},
                   {"fill", s::number(0.01, 0.99), false, "fraction of mirrors on (default 0.5)"},
                   {"file", s::string(4096), false, "PNG under the data dir, non-zero = on"}},
                  s::object()},
                 [this, dmdJson](CallContext& ctx, const Params& p) -> Expected<Json> {
                     if (p.has("seed") == p.has("file")) {
                         return Error::invalidParams("seed", "exactly one of seed and file",
                                                     std::string(p.has("seed") ? "both" : "neither"));
                     }
                     MaskChoice choice;
                     const CupGeometry& g = lab_->geometry();
                     if (p.has("seed")) {
                         choice.seed = p.at("seed").get<std::uint64_t>();
                         choice.fill = p.value("fill", 0.5);
                         auto image = core::randomBinaryMask(g.height, g.width, *choice.seed, *choice.fill);
                         if (!image) return fail(std::move(image).error());
                         choice.nominal = std::move(*image);
                     } else {
                         choice.file = p.at("file").get<std::string>();
                         auto image = readMaskFile(config_.dataDir, choice.file, g.height, g.width);
                         if (!image) return fail(std::move(image).error());
                         choice.nominal = std::move(*image);
                     }
                     auto bits = drivers::toBitPattern(choice.nominal);
                     if (!bits) return fail(std::move(bits).error());
                     choice.sha256 = drivers::sha256Hex(*bits);
                     return runJob(ctx, "dmd.load_mask", p.raw(), true,
                                   [this, choice, dmdJson](JobContext&) -> Expected<Json> {
                                       CUP_TRY(acquisition_->chooseMask(choice));
                                       return dmdJson();
                                   });
                 });

    // Camera (the readout camera and the streak sweep it records).
    auto cameraJson = [this]() -> Expected<Json> {
        auto camera = lab_->device("camera");
        if (!camera) return fail(std::move(camera).error());
        const auto settings = lab_->camera()->desired();
        const auto operate = acquisition_->operateSettings();
        Json j{{"exposure_us", units::secondsToUs(settings.exposure)},
               {"trigger", drivers::toString(settings.trigger)},
               {"time_range_ps", units::secondsToPs(operate.timeRange)},
               {"mcp_gain", operate.mcpGain},
               {"frames", lab_->geometry().frames},
               {"frame_interval_ps", units::secondsToPs(operate.timeRange) /
                                         static_cast<double>(lab_->geometry().frames)},
               {"width", settings.width},
               {"height", settings.height},
               {"pixel_format", drivers::toString(settings.pixelFormat)},
               {"state", drivers::toString(lab_->camera()->state())}};
        if (lab_->streak()) {
            auto streak = lab_->deviceDetail("streak");
            j["streak"] = streak ? (*streak)["read_back"] : Json(nullptr);
        }
        return j;
    };
    methods_.add({"camera.get", Role::kObserver, "Readout camera and streak sweep settings", {},
                  s::object()},
                 [this, cameraJson](CallContext& ctx, const Params&) -> Expected<Json> {
                     return readInstrument(ctx, "camera.get", cameraJson);  // reads the streak unit back
                 });
    methods_.add({"camera.configure", Role::kOperator,
                  "Exposure, trigger, sweep time range and MCP gain for the next shots",
                  {{"exposure_us", s::number(1, 60e6), false, "exposure"},
                   {"time_range_ps", s::number(1, 1e9), false, "streak sweep time range"},
                   {"mcp_gain", s::integer(0, 255), false, "MCP gain"},
                   {"trigger", s::oneOf({"software", "external"}), false, "trigger source"},
                   {"frames", s::integer(2, 1024), false, "frames B (fixed by the optics)"}},
                  s::object()},
                 [this, cameraJson](CallContext& ctx, const Params& p) -> Expected<Json> {
                     if (p.has("frames") && p.at("frames").get<std::size_t>() != lab_->geometry().frames) {
                         return Error::invalidParams(
                             "frames", std::to_string(lab_->geometry().frames) + " (the shear and mask fix B)",
                             static_cast<std::int64_t>(p.at("frames").get<int>()),
                             "frames is set by the optics (shear per frame and sensor rows), not per shot");
                     }
                     auto raw = p.raw();
                     return runJob(ctx, "camera.configure", raw, true, [this, raw, cameraJson](JobContext&) -> Expected<Json> {
                         if (raw.contains("exposure_us") || raw.contains("trigger")) {
                             Json settings = Json::object();
                             if (raw.contains("exposure_us")) settings["exposure_us"] = raw["exposure_us"];
                             if (raw.contains("trigger")) settings["trigger"] = raw["trigger"];
                             CUP_TRY(acquisition_->ensureReady("camera"));
                             CUP_TRY(lab_->configureDevice("camera", settings));
                         }
                         if (raw.contains("time_range_ps") || raw.contains("mcp_gain")) {
                             auto operate = acquisition_->operateSettings();
                             if (raw.contains("time_range_ps")) operate.timeRange = units::psToSeconds(raw["time_range_ps"].get<double>());
                             if (raw.contains("mcp_gain")) operate.mcpGain = raw["mcp_gain"].get<int>();
                             const auto previous = acquisition_->operateSettings();
                             acquisition_->setOperateSettings(operate);
                             if (auto applied = acquisition_->streakForShot(); !applied) {
                                 acquisition_->setOperateSettings(previous);
                                 return fail(std::move(applied).error());
                             }
                         }
                         return cameraJson();
                     });
                 });
}

}  // namespace cup::daemon

// calibrate.*, calibration.get, shot.*, recon.run, jobs.*: the work that owns the instruments
// runs as jobs; the rest reads the calibrations and the shot store.
#include <cup/core/units.h>
#include <cup/daemon/app.h>
#include <cup/daemon/array_encoding.h>

#include "../pictures/picture_png.h"
#include "../pictures/picture_service.h"
#include "../shot/acquisition.h"
#include "../shot/shot_pipeline.h"

namespace cup::daemon {

namespace s = proto::schema;
using proto::Params;
using proto::Role;

namespace {

std::vector<proto::ParamSpec> reconstructionParams() {
    return {{"algorithm", s::oneOf({"admm-tv", "gap-tv", "pnp-ffdnet"}), false,
             "reconstruction algorithm (default admm-tv)"},
            {"iterations", s::integer(1, 100000), false, "solver iterations (default 60)"},
            {"rho", s::number(0, 1e6), false, "ADMM penalty"},
            {"lambda", s::number(0, 1e6), false, "step on the data-fidelity projection"},
            {"tv_weight", s::number(0, 1e6), false, "TV weight (default 0.05)"},
            {"label", s::string(), false, "free text kept with the shot"},
            {"wait", s::boolean(), false, "reply when done (default true) or with {job_id} now"},
            {"timeout_s", s::number(0.1, 86400), false, "the shot's own deadline (default 120)"},
            {"save", s::boolean(), false, "write the result to disk (default true)"}};
}

// shot.data's pictures (angles, streak, montage as png); nullopt for the other items.
std::optional<Expected<Json>> pictureData(ShotStore& store, pictures::PictureService* service,
                                          const Params& p) {
    const std::string item = p.at("item").get<std::string>();
    const auto picture = pictures::parseItem(item);
    const std::string format = p.value("format", std::string(item == "montage" ? "npy" : "png"));
    // montage as npy is the plain array of every frame (storage's montage), as before.
    if (!picture || (*picture == pictures::PictureItem::kMontage && format != "png")) return std::nullopt;
    if (format != "png") return Error::invalidParams("format", "png for item " + item, format);
    if (service == nullptr) return Error::internal("the picture service is not running");
    const std::string shotId = p.at("shot_id").get<std::string>();
    auto summary = store.summary(shotId);
    if (!summary) return fail(std::move(summary).error());
    auto png = service->get(shotId, *summary, *picture, [&store, shotId]() -> Expected<pictures::ShotPictureInput> {
        auto record = store.load(shotId);
        if (!record) return fail(std::move(record).error());
        return pictures::pictureInputFromRecord(std::move(*record));
    });
    if (!png) return fail(std::move(png).error());
    return encodedArray(pictures::pngShape(*png), "uint8", "png", *png);
}

}  // namespace

void App::registerCalibrationMethods() {
    const std::vector<proto::ParamSpec> frames{
        {"frames", s::integer(1, 1024), false, "frames to average (default 16)"},
        {"wait", s::boolean(), false, "reply when done (default true)"}};
    using Step = Expected<Json> (Acquisition::*)(std::size_t, const std::stop_token&);
    const std::pair<const char*, Step> steps[] = {{"calibrate.dark", &Acquisition::calibrateDark},
                                                  {"calibrate.psf", &Acquisition::calibratePsf},
                                                  {"calibrate.mask", &Acquisition::calibrateMask}};
    const char* summaries[] = {
        "Dark frame: shutter closed, frames averaged; subtracted from every later shot",
        "Sensor PSF: Focus mode, DMD all on, a point-like source",
        "Measured mask: Focus mode, uniform light, flat field, deconvolved by the PSF"};
    for (std::size_t k = 0; k < 3; ++k) {
        const std::string name = steps[k].first;
        const Step step = steps[k].second;
        methods_.add({name, Role::kOperator, summaries[k], frames, s::object()},
                     [this, name, step](CallContext& ctx, const Params& p) -> Expected<Json> {
                         const auto n = static_cast<std::size_t>(p.value("frames", 16));
                         return runJob(ctx, name, p.raw(), p.value("wait", true),
                                       [this, n, step](JobContext& job) -> Expected<Json> {
                                           return ((*acquisition_).*step)(n, job.stop);
                                       },
                                       [this, name](const Expected<Json>& r) {
                                           if (r) bus_.publish("calibration.done", {{"step", name}, {"result", *r}});
                                       });
                     });
    }
    methods_.add({"calibrate.gain", Role::kOperator,
                  "Sensor gain, MCP excess noise and read noise by photon transfer: flat fields "
                  "at several lamp levels, Operate mode at the shots' MCP gain",
                  {{"levels", s::arrayOf(s::number(0, 1e6), 32), false,
                    "lamp levels, photoelectrons per pixel, at least 5 (default 0, 250, 1000, 2500, 5000)"},
                   {"frames", s::integer(2, 256), false, "frames per level (default 4)"},
                   {"wait", s::boolean(), false, "reply when done (default true)"}},
                  s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const auto levels = p.has("levels") ? p.at("levels").get<std::vector<double>>()
                                                         : kDefaultGainLevels;
                     if (levels.size() < kMinGainLevels) {
                         return Error::invalidParams("levels", "at least 5 lamp levels",
                                                     static_cast<std::int64_t>(levels.size()));
                     }
                     const auto n = static_cast<std::size_t>(p.value("frames", 4));
                     return runJob(ctx, "calibrate.gain", p.raw(), p.value("wait", true),
                                   [this, levels, n](JobContext& job) -> Expected<Json> {
                                       return acquisition_->calibrateGain(levels, n, job.stop);
                                   },
                                   [this](const Expected<Json>& r) {
                                       if (r) bus_.publish("calibration.done", {{"step", "calibrate.gain"}, {"result", *r}});
                                   });
                 });
    methods_.add({"calibration.get", Role::kObserver,
                  "The calibrations in force, with whether each is stale", {}, s::object()},
                 [this](CallContext&, const Params&) -> Expected<Json> {
                     std::string sha;
                     if (auto choice = acquisition_->maskChoice()) sha = choice->sha256;
                     Json all = calibrations_.describe(sha, lab_->geometry().sensorRows(),
                                                       lab_->geometry().width);
                     all["gain"] = calibrations_.describeGain(acquisition_->operateSettings().mcpGain);
                     return all;
                 });
}

void App::registerShotMethods() {
    auto acquireParams = reconstructionParams();
    acquireParams.insert(acquireParams.begin(),
                         {{"delay_fs", s::number(-1e7, 1e7), false, "move the stage here first"},
                          {"reconstruct", s::boolean(), false, "default true"},
                          {"analyze", s::boolean(), false, "default true"}});
    methods_.add({"shot.acquire", Role::kOperator,
                  "One single shot end to end: move, expose, reconstruct, analyse, save",
                  acquireParams, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     auto params = readShotParams(p, config_.maxIterations);
                     if (!params) return fail(std::move(params).error());
                     return runJob(ctx, "shot", p.raw(), p.value("wait", true),
                                   [this, params = *params](JobContext& job) -> Expected<Json> {
                                       auto shot = pipeline_->acquire(params, job);
                                       if (!shot) return fail(std::move(shot).error());
                                       return toJson(*shot);
                                   });
                 });
    methods_.add({"shot.get", Role::kObserver, "A stored shot's summary",
                  {{"shot_id", s::string(s::kMaxIdLength), true, "the shot"}}, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     // On a reader: an old shot's summary is read back from its file.
                     return readLater(ctx, [this, id = p.at("shot_id").get<std::string>()] {
                         return store_->summary(id);
                     });
                 });
    methods_.add({"shot.list", Role::kObserver, "Stored shots, newest first",
                  {{"limit", s::integer(1, 10000), false, "at most this many (default 50)"},
                   {"before", s::string(s::kMaxIdLength), false, "only shots older than this shot id"}},
                  {{"type", "array"}}},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     std::optional<std::string> before;
                     if (p.has("before")) before = p.at("before").get<std::string>();
                     const auto limit = static_cast<std::size_t>(p.value("limit", 50));
                     return readLater(ctx, [this, limit, before]() -> Expected<Json> {
                         return Json(store_->list(limit, before));
                     });
                 });
    methods_.add({"shot.data", Role::kObserver,
                  "A stored shot's raw frame, mask, cube, one frame or a montage as npy or png",
                  {{"shot_id", s::string(s::kMaxIdLength), true, "the shot"},
                   {"item", s::oneOf({"raw", "mask", "cube", "frame", "montage", "angles", "streak"}), true,
                    "what: arrays, or the operator's pictures (montage as png: every k-th frame in "
                    "colour with its time; angles: angle vs time with fit and theory; streak: the "
                    "dark-subtracted sensor frame)"},
                   {"index", s::integer(0, 100000), false, "the frame, for item frame"},
                   {"format", s::oneOf({"npy", "png"}), false, "default npy (png for angles and streak)"}},
                  s::object()},
                 [this](CallContext& ctx, const Params& params) -> Expected<Json> {
                     // On a reader: an HDF5 file is read (and a picture maybe drawn) per call.
                     return readLater(ctx, [this, params] { return shotData(params); });
                 });
    auto reconParams = reconstructionParams();
    reconParams.insert(reconParams.begin(), {"shot_id", s::string(s::kMaxIdLength), true, "the stored shot"});
    methods_.add({"recon.run", Role::kOperator,
                  "Reconstruct and analyse a stored raw frame again with other parameters",
                  reconParams, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     auto params = readShotParams(p, config_.maxIterations);
                     if (!params) return fail(std::move(params).error());
                     const std::string shotId = p.at("shot_id").get<std::string>();
                     // not_found now, not from the job (and from memory: this is the io thread)
                     if (!store_->contains(shotId)) {
                         Error e = Error::notFound("shot", "no shot " + shotId + " is stored (see shot.list)");
                         e.data["shot_id"] = shotId;
                         return e;
                     }
                     return runJob(ctx, "recon", p.raw(), p.value("wait", true),
                                   [this, shotId, params = *params](JobContext& job) -> Expected<Json> {
                                       auto shot = pipeline_->reconstructStored(shotId, params, job);
                                       if (!shot) return fail(std::move(shot).error());
                                       return toJson(*shot);
                                   },
                                   [this](const Expected<Json>& r) {
                                       if (r) bus_.publish("recon.done", *r);
                                   });
                 });
}

Expected<Json> App::shotData(const Params& p) {
    if (auto picture = pictureData(*store_, pictures_.get(), p)) return std::move(*picture);
    auto record = store_->load(p.at("shot_id").get<std::string>());
    if (!record) return fail(std::move(record).error());
    const std::string item = p.at("item").get<std::string>();
    const std::string format = p.value("format", std::string("npy"));
    const bool png = format == "png";
    if (item == "raw") {
        const auto& r = record->raw;
        auto bytes = png ? pngBytes(r) : Expected<std::vector<std::uint8_t>>(npyBytes({r.height, r.width}, r.pixels));
        if (!bytes) return fail(std::move(bytes).error());
        return encodedArray({r.height, r.width}, "uint16", format, *bytes);
    }
    if (item == "mask") {
        const std::vector<std::size_t> shape{record->maskHeight, record->maskWidth};
        auto bytes = png ? pngBytesMask(record->mask, record->maskHeight, record->maskWidth)
                         : Expected<std::vector<std::uint8_t>>(npyBytes(shape, record->mask));
        if (!bytes) return fail(std::move(bytes).error());
        return encodedArray(shape, "uint8", format, *bytes);
    }
    if (!record->cube) {
        return Error::notFound("cube", "shot " + record->shotId + " has no reconstruction (it was taken with reconstruct false); run recon.run");
    }
    const core::Cube& cube = *record->cube;
    if (item == "cube") {
        if (png) {
            return Error::invalidParams("format", "npy for item cube (use montage or frame for png)", format);
        }
        const std::vector<std::size_t> shape{cube.frames(), cube.height(), cube.width()};
        return encodedArray(shape, "float32", format,
                            npyBytes(shape, std::span<const float>(cube.data(), cube.size())));
    }
    core::Image image;
    if (item == "frame") {
        const auto index = static_cast<std::size_t>(p.value("index", 0));
        if (index >= cube.frames()) {
            return Error::invalidParams("index", "0 to " + std::to_string(cube.frames() - 1),
                                        static_cast<std::int64_t>(index));
        }
        image = core::Image(cube.height(), cube.width());
        const float* frame = cube.data() + index * cube.height() * cube.width();
        std::copy(frame, frame + image.size(), image.data());
    } else {
        image = montage(cube);
    }
    auto bytes = png ? pngBytes(image)
                     : Expected<std::vector<std::uint8_t>>(npyBytes(
                           {image.height(), image.width()},
                           std::span<const float>(image.data(), image.size())));
    if (!bytes) return fail(std::move(bytes).error());
    return encodedArray({image.height(), image.width()}, png ? "uint16" : "float32", format, *bytes);
}

void App::registerJobMethods() {
    methods_.add({"jobs.get", Role::kObserver, "A job's state, progress and result",
                  {{"job_id", s::string(s::kMaxIdLength), true, "the job"}}, s::object()},
                 [this](CallContext&, const Params& p) -> Expected<Json> {
                     return jobs_->get(p.at("job_id").get<std::string>());
                 });
    methods_.add({"jobs.cancel", Role::kOperator,
                  "Cancel a job (a reconstruction stops within one iteration)",
                  {{"job_id", s::string(s::kMaxIdLength), true, "the job"}}, s::object()},
                 [this](CallContext&, const Params& p) -> Expected<Json> {
                     return jobs_->cancel(p.at("job_id").get<std::string>());
                 });
}

}  // namespace cup::daemon

#include "shot_pictures.h"

#include <cup/core/calibration.h>
#include <cup/proto/json_read.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "angle_plot.h"
#include "frame_montage.h"
#include "streak_image.h"

namespace cup::daemon::pictures {
namespace {

using Json = nlohmann::json;

double numberAt(const Json& object, const char* key) {
    if (!object.is_object()) return std::numeric_limits<double>::quiet_NaN();
    const auto it = object.find(key);
    return it != object.end() && it->is_number() ? it->get<double>()
                                                 : std::numeric_limits<double>::quiet_NaN();
}

std::string stringAt(const Json& object, const char* key) {
    if (!object.is_object()) return {};
    const auto it = object.find(key);
    return it != object.end() && it->is_string() ? it->get<std::string>() : std::string();
}

// An array of numbers; null (how NaN goes into JSON) or another type becomes NaN, which the
// plot then refuses by name.
std::vector<double> numbersAt(const Json& object, const char* key) {
    std::vector<double> out;
    const auto it = object.find(key);
    if (it == object.end() || !it->is_array()) return out;
    for (const Json& v : *it) {
        out.push_back(v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN());
    }
    return out;
}

// "<id>, delay 30 fs": what each picture's title says about the shot.
std::string titleOf(const ShotPictureInput& in) {
    std::string t = "shot " + in.shotId;
    const double delay = numberAt(in.summary, "delay_fs");
    if (std::isfinite(delay)) {
        char buffer[48];
        std::snprintf(buffer, sizeof buffer, ", delay %.4g fs", delay);
        t += buffer;
    }
    return t;
}

Error missing(const std::string& shotId, PictureItem item, const std::string& why) {
    Error e = Error::notFound(
        std::string(itemName(item)),
        "shot " + shotId + " has no " + std::string(itemName(item)) + " picture: " + why);
    e.data["shot_id"] = shotId;
    e.data["item"] = std::string(itemName(item));
    return e;
}

}  // namespace

std::string_view itemName(PictureItem item) {
    switch (item) {
        case PictureItem::kMontage:
            return "montage";
        case PictureItem::kAngles:
            return "angles";
        case PictureItem::kStreak:
            return "streak";
    }
    return "?";
}

std::optional<PictureItem> parseItem(std::string_view name) {
    for (PictureItem item : kPictureItems) {
        if (itemName(item) == name) return item;
    }
    return std::nullopt;
}

std::string pictureFileName(const std::string& shotId, PictureItem item) {
    return shotId + "." + std::string(itemName(item)) + ".png";
}

Expected<ShotPictureInput> pictureInputFromRecord(ShotRecord record) {
    ShotPictureInput in;
    in.shotId = record.shotId;
    in.summary = std::move(record.summary);
    in.cube = std::move(record.cube);
    in.timesPs = std::move(record.timesPs);
    in.anglesDeg = std::move(record.anglesDeg);
    if (record.raw.height > 0 && record.raw.width > 0) {
        auto streak =
            record.dark
                ? core::subtractDark(record.raw, *record.dark)
                : core::subtractDark(record.raw, core::Image(record.raw.height, record.raw.width));
        if (!streak) return fail(std::move(streak).error());
        in.streak = std::move(*streak);
    }
    return in;
}

Status pictureAvailable(const std::string& shotId, const Json& summary, PictureItem item) {
    switch (item) {
        case PictureItem::kMontage:
            if (proto::member(summary, "reconstruction") == nullptr ||
                !proto::member(summary, "reconstruction")->is_object()) {
                return missing(shotId, item, "it was taken with reconstruct false");
            }
            return ok();
        case PictureItem::kAngles: {
            const Json& analysis = proto::objectAt(summary, "analysis");
            if (!analysis.is_object() || !analysis.contains("method")) {
                return missing(shotId, item,
                               "it was not analysed (taken with reconstruct or analyze false)");
            }
            const Json times = proto::valueAt(analysis, "times_ps");
            if (!times.is_array() || times.size() < 2) {
                return missing(shotId, item,
                               "its analysis measured no petal angles on the reconstructed "
                               "frames (see analysis.warnings)");
            }
            return ok();
        }
        case PictureItem::kStreak:
            return ok();
    }
    return ok();
}

Expected<std::vector<std::uint8_t>> renderPicture(const ShotPictureInput& in, PictureItem item) {
    CUP_TRY(pictureAvailable(in.shotId, in.summary, item));
    switch (item) {
        case PictureItem::kMontage: {
            if (!in.cube) return missing(in.shotId, item, "its file holds no reconstruction");
            const double interval =
                numberAt(proto::objectAt(in.summary, "reconstruction"), "frame_interval_ps");
            return renderMontagePng(*in.cube, interval, titleOf(in));
        }
        case PictureItem::kAngles: {
            const Json& a = proto::objectAt(in.summary, "analysis");
            AnglePlotInput plot;
            plot.timesPs = in.timesPs;
            plot.anglesDeg = in.anglesDeg;
            if (plot.timesPs.empty()) {  // the summary carries them too
                plot.timesPs = numbersAt(a, "times_ps");
                plot.anglesDeg = numbersAt(a, "angles_deg");
            }
            plot.omegaDegPerPs = numberAt(a, "omega_deg_per_ps");
            plot.omegaStderrDegPerPs = numberAt(a, "omega_stderr_deg_per_ps");
            plot.method = stringAt(a, "method");
            plot.theoryOmegaDegPerPs = numberAt(a, "theory_omega_deg_per_ps");
            plot.title = titleOf(in) + ": petal angle vs time";
            return renderAnglePlotPng(plot);
        }
        case PictureItem::kStreak:
            if (!in.streak) return missing(in.shotId, item, "its file holds no raw frame");
            return renderStreakPng(*in.streak, titleOf(in));
    }
    return Error::internal("unknown picture item");
}

}  // namespace cup::daemon::pictures

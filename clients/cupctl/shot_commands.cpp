// The shot commands: shot (acquire, with progress), shots, get, save.
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>

#include "base64.h"
#include "commands.h"
#include "output.h"
#include "progress.h"
#include "session.h"
#include "shot_summary.h"

namespace cup::cupctl {

namespace {

struct ShotOptions {
    std::optional<double> delayFs;
    std::optional<std::string> label;
    bool wait = true;
    std::optional<std::string> algorithm;
    std::optional<int> iterations;
    std::optional<double> timeoutS;
    bool json = false;
    bool show = false;          // fetch the shot's pictures and write them
    std::string showDir = ".";  // where
};

Status writeFile(const std::string& path, const std::string& bytes);

// `shot --show`: the shot's pictures through shot.data, written as DIR/<id>.<item>.png; the
// paths go to stdout (to stderr with --json, whose stdout is the summary alone). A picture
// the shot does not have (no reconstruction: no montage, no angles) is a note, not a failure.
// The file names come from cupd's shot_id, so that id is held to the daemon's own rule first:
// a reply cannot make cupctl write outside --show-dir ("../x", "/etc/x") or anywhere odd.
Status showPictures(Session& session, const Json& summary, const ShotOptions& o) {
    const Json id = summary.is_object() ? summary.value("shot_id", Json()) : Json();
    if (!id.is_string() || !isValidShotId(id.get_ref<const std::string&>())) {
        return localError(
            ErrorCode::kInternal,
            "cupd's result " +
                (id.is_null() ? std::string("has no shot_id")
                              : "names the shot " + id.dump() + ", which is not a valid shot id") +
                " (1 to 128 letters, digits, '-' or '_'); --show writes no pictures for it");
    }
    const std::string shotId = id.get<std::string>();
    if (summary.value("file", Json()).is_null()) {
        return localError(ErrorCode::kInvalidState,
                          "shot " + shotId + " was not saved (save false): it has no pictures");
    }
    std::ostream& out = o.json ? std::cerr : std::cout;
    for (const char* item : {"montage", "angles", "streak"}) {
        auto data = session.call("shot.data",
                                 Json{{"shot_id", shotId}, {"item", item}, {"format", "png"}},
                                 kLongWait);
        if (!data && data.error().code == ErrorCode::kNotFound) {
            std::cerr << "no " << item << " picture: " << data.error().message << "\n";
            continue;
        }
        if (!data) return fail(std::move(data).error());
        if (!data->is_object() || !data->contains("data") || !(*data)["data"].is_string()) {
            return localError(ErrorCode::kInternal,
                              std::string("shot.data answered without base64 `data` for ") + item);
        }
        auto bytes = decodeBase64((*data)["data"].get_ref<const std::string&>());
        if (!bytes) return fail(std::move(bytes).error());
        const std::filesystem::path path =
            std::filesystem::path(o.showDir) / (shotId + "." + item + ".png");
        CUP_TRY(writeFile(path.string(), *bytes));
        out << item << ": " << path.string() << "\n";
    }
    return ok();
}

Json shotParams(const ShotOptions& o) {
    Json p = Json::object();
    if (o.delayFs) p["delay_fs"] = *o.delayFs;
    if (o.label) p["label"] = *o.label;
    if (o.algorithm) p["algorithm"] = *o.algorithm;
    if (o.iterations) p["iterations"] = *o.iterations;
    if (o.timeoutS) p["timeout_s"] = *o.timeoutS;
    p["wait"] = o.wait;
    return p;
}

Status runShot(Session& session, const ShotOptions& o) {
    if (o.show && !o.wait) {
        return localError(ErrorCode::kInvalidParams,
                          "--show needs the shot's result: drop --no-wait");
    }
    if (o.show) {
        std::error_code ec;
        if (!std::filesystem::is_directory(o.showDir, ec)) {
            return localError(ErrorCode::kInvalidParams,
                              "--show-dir " + o.showDir + " is not a folder");
        }
    }
    if (!o.wait) {
        auto started = session.call("shot.acquire", shotParams(o));
        if (!started) return fail(std::move(started).error());
        if (o.json) {
            std::cout << started->dump() << "\n";
        } else {
            const std::string job =
                scalar(started->is_object() ? started->value("job_id", Json()) : Json());
            std::cout << "job " << job << " started; follow it with `cupctl events shot.progress "
                      << "shot.done shot.failed`, or: cupctl call jobs.get '{\"job_id\":\"" << job
                      << "\"}'\n";
        }
        return ok();
    }
    // Subscribed on the same connection before the shot starts, so that no stage is missed.
    // Progress is a nicety: a daemon that cannot stream it still takes the shot.
    const bool terminal = isatty(STDERR_FILENO) == 1;
    ShotProgress progress(std::cerr, terminal);
    client::EventHandler onEvent;
    auto subscribed = session.call("events.subscribe", Json{{"topics", {"shot.progress"}}});
    if (subscribed) {
        onEvent = [&progress](const Json& event) { progress.onEvent(event); };
    } else if (client::isTransportError(subscribed.error())) {
        return fail(std::move(subscribed).error());
    }
    // The client waits a little longer than the shot's own deadline, so that cupd's timeout
    // error (with its detail) arrives rather than the client's.
    const Seconds wait = o.timeoutS ? Seconds(*o.timeoutS + 30) : kLongWait;
    auto summary = session.call("shot.acquire", shotParams(o), wait, onEvent);
    progress.finish();
    if (!summary) return fail(std::move(summary).error());
    std::cout << (o.json ? summary->dump() + "\n" : formatShotSummary(*summary));
    if (o.show) return showPictures(session, *summary, o);
    return ok();
}

struct SaveOptions {
    std::string shotId;
    std::string item;
    std::string file;
    std::optional<int> index;
    std::optional<std::string> format;
};

// Writes next to the target and renames, so that a failed save never leaves half a file
// under the name asked for.
Status writeFile(const std::string& path, const std::string& bytes) {
    if (path == "-") {
        std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        std::cout.flush();
        return ok();
    }
    const std::string temporary = path + ".part";
    {
        std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
        if (!out) {
            return localError(ErrorCode::kInternal,
                              "cannot write " + temporary + ": " + std::strerror(errno));
        }
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        out.close();
        if (!out) {
            std::error_code ignored;
            std::filesystem::remove(temporary, ignored);
            return localError(ErrorCode::kInternal, "cannot write " + temporary);
        }
    }
    std::error_code ec;
    std::filesystem::rename(temporary, path, ec);
    if (ec) {
        std::filesystem::remove(temporary, ec);
        return localError(ErrorCode::kInternal, "cannot write " + path + ": " + ec.message());
    }
    return ok();
}

Status runSave(Session& session, const SaveOptions& o) {
    Json p{{"shot_id", o.shotId}, {"item", o.item}};
    if (o.index) p["index"] = *o.index;
    if (o.format) p["format"] = *o.format;
    auto data = session.call("shot.data", p, kLongWait);
    if (!data) return fail(std::move(data).error());
    if (!data->is_object() || data->value("encoding", Json()) != "base64" ||
        !data->contains("data") || !(*data)["data"].is_string()) {
        return localError(ErrorCode::kInternal,
                          "shot.data answered without base64 `data`; cupctl cannot save it");
    }
    auto bytes = decodeBase64((*data)["data"].get_ref<const std::string&>());
    if (!bytes) return fail(std::move(bytes).error());
    CUP_TRY(writeFile(o.file, *bytes));
    // With FILE "-" the bytes own stdout; the note goes to stderr.
    std::ostream& note = o.file == "-" ? std::cerr : std::cout;
    std::string shape;
    for (const auto& d : data->value("shape", Json::array())) {
        appendItem(shape, "x", scalar(d));
    }
    note << "saved " << o.item << (o.index ? " " + std::to_string(*o.index) : "") << " of shot "
         << o.shotId << " (" << (shape.empty() ? "?" : shape) << " "
         << scalar(data->value("dtype", Json("?"))) << ", " << o.format.value_or("npy") << ", "
         << bytes->size() << " bytes) to " << o.file << "\n";
    return ok();
}

}  // namespace

void addShotCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    auto shot = std::make_shared<ShotOptions>();
    CLI::App* acquire = app.add_subcommand(
        "shot", "Take one shot (shot.acquire): progress on stderr, the summary on stdout");
    acquire->add_option("--delay-fs", shot->delayFs, "move the stage to this delay first, fs");
    acquire->add_option("--label", shot->label, "free text kept with the shot");
    acquire->add_flag("--wait,!--no-wait", shot->wait,
                      "wait for the result (default), or return the job id at once");
    acquire->add_option("--algorithm", shot->algorithm, "admm-tv (default), gap-tv, pnp-ffdnet");
    acquire->add_option("--iterations", shot->iterations, "solver iterations");
    acquire->add_option("--timeout-s", shot->timeoutS, "the shot's own deadline in cupd, s");
    acquire->add_flag("--json", shot->json, "print cupd's result as one line of JSON");
    acquire->add_flag("--show", shot->show,
                      "then write the shot's pictures (montage, angles, streak) as PNG files "
                      "and print their paths");
    acquire->add_option("--show-dir", shot->showDir,
                        "folder for the --show pictures (default: the current one)");
    acquire->callback([=] {
        *exitCode = runWithSession(*target, "shot", [&](Session& s) { return runShot(s, *shot); });
    });

    auto limit = std::make_shared<std::optional<int>>();
    auto json = std::make_shared<bool>(false);
    CLI::App* shots = app.add_subcommand("shots", "Stored shots, newest first (shot.list)");
    shots->add_option("--limit", *limit, "at most this many");
    shots->add_flag("--json", *json, "one line of JSON");
    shots->callback([=] {
        *exitCode = runWithSession(*target, "shots", [&](Session& s) -> Status {
            Json p = Json::object();
            if (*limit) p["limit"] = **limit;
            auto list = s.call("shot.list", p);
            if (!list) return fail(std::move(list).error());
            std::cout << (*json ? list->dump() + "\n" : formatShotTable(*list));
            return ok();
        });
    });

    auto shotId = std::make_shared<std::string>();
    CLI::App* get = app.add_subcommand("get", "One stored shot's summary (shot.get)");
    get->add_option("shot", *shotId, "the shot id")->required();
    get->add_flag("--json", *json, "one line of JSON");
    get->callback([=] {
        *exitCode = runWithSession(*target, "get", [&](Session& s) -> Status {
            auto summary = s.call("shot.get", Json{{"shot_id", *shotId}});
            if (!summary) return fail(std::move(summary).error());
            std::cout << (*json ? summary->dump() + "\n" : formatShotSummary(*summary));
            return ok();
        });
    });

    auto save = std::make_shared<SaveOptions>();
    CLI::App* saveCmd = app.add_subcommand(
        "save", "Write a shot's array to a file (shot.data): cupctl save SHOT ITEM FILE");
    saveCmd->add_option("shot", save->shotId, "the shot id")->required();
    saveCmd->add_option("item", save->item, "raw, mask, cube, frame or montage")->required();
    saveCmd->add_option("file", save->file, "where to write it (- for stdout)")->required();
    saveCmd->add_option("--index", save->index, "which frame, for item frame");
    saveCmd->add_option("--format", save->format, "npy (default) or png");
    saveCmd->callback([=] {
        *exitCode = runWithSession(*target, "save", [&](Session& s) { return runSave(s, *save); });
    });
}

}  // namespace cup::cupctl

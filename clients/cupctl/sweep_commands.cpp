// The sweep commands: sweep start (with a progress bar per point and the live fit), get, list,
// pause, resume, stop, abort.
#include <unistd.h>

#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <vector>

#include "commands.h"
#include "output.h"
#include "progress.h"
#include "session.h"

namespace cup::cupctl {

namespace {

struct StartOptions {
    std::optional<double> startFs, stopFs, stepFs;
    std::vector<double> delaysFs;
    std::optional<int> shotsPerPoint;
    std::optional<std::string> onError;
    std::optional<int> retries;
    std::optional<std::string> algorithm;
    std::optional<int> iterations;
    std::optional<std::string> label;
    bool wait = false;
    bool json = false;
};

Json startParams(const StartOptions& o) {
    Json p = Json::object();
    if (!o.delaysFs.empty()) p["delays_fs"] = o.delaysFs;
    if (o.startFs) p["start_fs"] = *o.startFs;
    if (o.stopFs) p["stop_fs"] = *o.stopFs;
    if (o.stepFs) p["step_fs"] = *o.stepFs;
    if (o.shotsPerPoint) p["shots_per_point"] = *o.shotsPerPoint;
    if (o.onError) p["on_error"] = *o.onError;
    if (o.retries) p["retries"] = *o.retries;
    if (o.algorithm) p["algorithm"] = *o.algorithm;
    if (o.iterations) p["iterations"] = *o.iterations;
    if (o.label) p["label"] = *o.label;
    return p;
}

bool ended(const std::string& state) {
    return state != "running";  // paused and interrupted end the wait too: nothing more comes
}

std::string fitLine(const Json& fit) {
    if (!fit.is_object()) return {};
    std::ostringstream s;
    s << "fit (" << scalar(fit.value("points", Json())) << " points): time zero "
      << fixed(fit.value("time_zero_fs", Json()), 3) << " ± " << fixed(fit.value("time_zero_stderr_fs", Json()), 3)
      << " fs, slope " << number(fit.value("slope_deg_per_ps_per_fs", Json()), 5) << " ± "
      << number(fit.value("slope_stderr", Json()), 2) << " °/ps/fs, chirp "
      << number(fit.value("chirp_rad_per_ps2", Json()), 5) << " rad/ps², τ0 "
      << fixed(fit.value("tau0_fs_estimate", Json()), 2) << " ± " << fixed(fit.value("tau0_stderr_fs", Json()), 2)
      << " fs, χ²/ν " << number(fit.value("reduced_chi2", Json()), 3);
    return s.str();
}

std::string pointLine(const Json& data) {
    const Json p = data.value("point", Json::object());
    std::ostringstream s;
    s << "point " << scalar(data.value("done_points", Json())) << "/" << scalar(data.value("total_points", Json()))
      << "  δt " << fixed(p.value("delay_fs", Json()), 2) << " fs  " << scalar(p.value("status", Json()));
    if (p.value("status", std::string()) == "ok") {
        s << "  Ω " << number(p.value("omega_deg_per_ps", Json()), 6) << " ± "
          << number(p.value("omega_stderr_deg_per_ps", Json()), 2) << " °/ps  theory "
          << number(p.value("theory_omega_deg_per_ps", Json()), 6);
    } else if (p.contains("error")) {
        s << "  " << scalar(p["error"].value("message", Json()));
    }
    return s.str();
}

// The sweep's end as a failure, when it did not end done: so that scripts can branch on the
// exit status (aborted 10, the failure's own class otherwise).
Status outcome(const Json& sweep) {
    const std::string state = sweep.value("state", std::string());
    if (state == "done" || state == "paused" || state == "interrupted") return ok();
    if (state == "aborted") return localError(ErrorCode::kAborted, "sweep " + scalar(sweep["sweep_id"]) + " was aborted");
    const Json e = sweep.value("error", Json::object());
    Error error{e.is_object() && e.contains("code") ? static_cast<ErrorCode>(e["code"].get<int>()) : ErrorCode::kInternal,
                e.is_object() ? e.value("message", std::string("the sweep failed")) : std::string("the sweep failed"),
                {}};
    return fail(std::move(error));
}

Status runStart(Session& session, const StartOptions& o) {
    if (!o.delaysFs.empty() && (o.startFs || o.stopFs || o.stepFs)) {
        return localError(ErrorCode::kInvalidParams, "give --delays-fs or --start-fs/--stop-fs/--step-fs, not both");
    }
    if (!o.wait) {
        auto started = session.call("sweep.start", startParams(o));
        if (!started) return fail(std::move(started).error());
        if (o.json) {
            std::cout << started->dump() << "\n";
        } else {
            std::cout << "sweep " << scalar(started->value("sweep_id", Json())) << " started ("
                      << scalar(started->value("total_points", Json())) << " points, job "
                      << scalar(started->value("job_id", Json())) << "); follow it with `cupctl sweep get "
                      << scalar(started->value("sweep_id", Json())) << "`\n";
        }
        return ok();
    }
    // Subscribed before the start, on this connection, so that no point is missed; events that
    // come before the start's answer are kept until the sweep's id is known.
    auto subscribed = session.call("events.subscribe",
                                   Json{{"topics", {"sweep.point", "sweep.state", "shot.progress"}}});
    if (!subscribed) return fail(std::move(subscribed).error());
    const bool terminal = isatty(STDERR_FILENO) == 1;
    ShotProgress progress(std::cerr, terminal);
    std::vector<Json> early;
    auto started = session.call("sweep.start", startParams(o), kQuickWait,
                                [&](const Json& event) { early.push_back(event); });
    if (!started) return fail(std::move(started).error());
    const Json id = started->value("sweep_id", Json());
    if (!o.json) {
        std::cerr << "sweep " << scalar(id) << ": " << scalar(started->value("total_points", Json()))
                  << " points\n";
    }
    std::string state = "running";
    auto handle = [&](const Json& event) {
        const Json params = event.value("params", Json::object());
        const std::string topic = params.value("topic", std::string());
        const Json data = params.value("data", Json::object());
        if (topic == "shot.progress") {
            if (!o.json) progress.onEvent(event);
            return;
        }
        if (!data.is_object() || data.value("sweep_id", Json()) != id) return;
        if (topic == "sweep.point") {
            progress.finish();
            if (!o.json) {
                std::cerr << pointLine(data) << "\n";
                if (const std::string fit = fitLine(data.value("fit", Json())); !fit.empty()) {
                    std::cerr << "  " << fit << "\n";
                }
            }
        } else if (topic == "sweep.state") {
            state = data.value("state", state);
        }
    };
    for (const auto& e : early) handle(e);
    while (!ended(state)) {
        auto event = session.nextEvent(Seconds(10));
        if (event) {
            handle(*event);
            continue;
        }
        if (client::isTransportError(event.error())) return fail(std::move(event).error());
        // Quiet for a while (a long point): ask, in case an event was dropped.
        auto now = session.call("sweep.get", Json{{"sweep_id", id}});
        if (!now) return fail(std::move(now).error());
        state = now->value("state", state);
    }
    progress.finish();
    auto sweep = session.call("sweep.get", Json{{"sweep_id", id}});
    if (!sweep) return fail(std::move(sweep).error());
    if (o.json) {
        std::cout << sweep->dump() << "\n";
    } else {
        std::cout << "sweep " << scalar(id) << " " << scalar(sweep->value("state", Json())) << ": "
                  << scalar(sweep->value("done_points", Json())) << "/"
                  << scalar(sweep->value("total_points", Json())) << " points, "
                  << scalar(sweep->value("ok_points", Json())) << " ok\n";
        const std::string fit = fitLine(sweep->value("fit", Json()));
        std::cout << (fit.empty() ? "no fit (fewer than 3 points with Ω)" : fit) << "\n";
        if (sweep->value("plot", Json()).is_string()) std::cout << "plot " << scalar((*sweep)["plot"]) << "\n";
        std::cout << "record " << scalar(sweep->value("file", Json())) << "\n";
    }
    return outcome(*sweep);
}

void printSweep(const Json& sweep, bool json) {
    if (json) {
        std::cout << sweep.dump() << "\n";
        return;
    }
    std::cout << "sweep " << scalar(sweep.value("sweep_id", Json())) << "  " << scalar(sweep.value("state", Json()))
              << "  " << scalar(sweep.value("done_points", Json())) << "/" << scalar(sweep.value("total_points", Json()))
              << " points\n";
    for (const auto& p : sweep.value("points", Json::array())) {
        std::cout << "  " << pointLine(Json{{"point", p}, {"done_points", p.value("index", 0) + 1},
                                            {"total_points", sweep.value("total_points", Json())}})
                  << "\n";
    }
    const std::string fit = fitLine(sweep.value("fit", Json()));
    if (!fit.empty()) std::cout << fit << "\n";
    if (sweep.value("error", Json()).is_object()) std::cout << "error: " << scalar(sweep["error"].value("message", Json())) << "\n";
}

}  // namespace

void addSweepCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    CLI::App* sweep = app.add_subcommand("sweep", "Delay sweeps: start, get, list, pause, resume, stop, abort");
    sweep->require_subcommand(1);
    auto json = std::make_shared<bool>(false);

    auto o = std::make_shared<StartOptions>();
    CLI::App* start = sweep->add_subcommand("start", "Start a sweep of δt (sweep.start)");
    start->add_option("--start-fs", o->startFs, "first delay, fs");
    start->add_option("--stop-fs", o->stopFs, "last delay, fs");
    start->add_option("--step-fs", o->stepFs, "step, fs (towards --stop-fs)");
    start->add_option("--delays-fs", o->delaysFs, "or the delays as a list: a,b,c")->delimiter(',');
    start->add_option("--shots-per-point", o->shotsPerPoint, "shots at each delay (default 1)");
    start->add_option("--on-error", o->onError, "abort (default), retry or skip");
    start->add_option("--retries", o->retries, "extra attempts per point with --on-error retry");
    start->add_option("--algorithm", o->algorithm, "admm-tv (default), gap-tv");
    start->add_option("--iterations", o->iterations, "solver iterations per shot");
    start->add_option("--label", o->label, "free text kept with each shot");
    start->add_flag("--wait", o->wait, "follow it to the end: a line per point, the live fit");
    start->add_flag("--json", o->json, "print cupd's result as one line of JSON");
    start->callback([=] {
        *exitCode = runWithSession(*target, "sweep start", [&](Session& s) { return runStart(s, *o); });
    });

    auto id = std::make_shared<std::string>();
    CLI::App* get = sweep->add_subcommand("get", "A sweep's state, points and fit (sweep.get)");
    get->add_option("sweep", *id, "the sweep id")->required();
    get->add_flag("--json", *json, "one line of JSON");
    get->callback([=] {
        *exitCode = runWithSession(*target, "sweep get", [&](Session& s) -> Status {
            auto r = s.call("sweep.get", Json{{"sweep_id", *id}});
            if (!r) return fail(std::move(r).error());
            printSweep(*r, *json);
            return ok();
        });
    });

    auto limit = std::make_shared<std::optional<int>>();
    CLI::App* list = sweep->add_subcommand("list", "Sweeps, newest first (sweep.list)");
    list->add_option("--limit", *limit, "at most this many");
    list->add_flag("--json", *json, "one line of JSON");
    list->callback([=] {
        *exitCode = runWithSession(*target, "sweep list", [&](Session& s) -> Status {
            Json p = Json::object();
            if (*limit) p["limit"] = **limit;
            auto r = s.call("sweep.list", p);
            if (!r) return fail(std::move(r).error());
            if (*json) {
                std::cout << r->dump() << "\n";
                return ok();
            }
            for (const auto& row : *r) {
                std::cout << scalar(row.value("sweep_id", Json())) << "  " << scalar(row.value("state", Json()))
                          << "  " << scalar(row.value("done_points", Json())) << "/"
                          << scalar(row.value("total_points", Json())) << "  time zero "
                          << fixed(row.value("time_zero_fs", Json()), 3) << " fs  " << scalar(row.value("created", Json()))
                          << "\n";
            }
            return ok();
        });
    });

    for (const char* verb : {"pause", "resume", "stop", "abort"}) {
        const std::string name = verb;
        CLI::App* c = sweep->add_subcommand(name, "sweep." + name);
        c->add_option("sweep", *id, "the sweep id")->required();
        c->add_flag("--json", *json, "one line of JSON");
        c->callback([=] {
            *exitCode = runWithSession(*target, "sweep " + name, [&](Session& s) -> Status {
                // stop waits for the current point to finish: as long as a shot may take.
                auto r = s.call("sweep." + name, Json{{"sweep_id", *id}}, kLongWait);
                if (!r) return fail(std::move(r).error());
                printSweep(*r, *json);
                return ok();
            });
        });
    }
}

}  // namespace cup::cupctl

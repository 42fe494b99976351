// The instrument commands: devices, stage move|get, source set|get, calibrate dark|gain|sweep|psf|mask.
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "commands.h"
#include "output.h"
#include "session.h"

namespace cup::cupctl {

namespace {

// Calls `method` and prints its result (fields, or one line of JSON).
int callAndPrint(const Target& target, const std::string& command, const std::string& method,
                 const Json& params, Seconds wait, bool json) {
    return runWithSession(target, command, [&](Session& s) -> Status {
        auto result = s.call(method, params, wait);
        if (!result) return fail(std::move(result).error());
        printResult(std::cout, *result, json);
        return ok();
    });
}

void printDevices(const Json& list) {
    std::printf("%-8s %-7s %-9s %-13s %s\n", "NAME", "KIND", "BACKEND", "STATE", "ADDRESS");
    if (!list.is_array()) return;
    for (const auto& d : list) {
        if (!d.is_object()) continue;
        std::printf(
            "%-8s %-7s %-9s %-13s %s\n", scalar(d.value("name", Json())).c_str(),
            scalar(d.value("kind", Json())).c_str(), scalar(d.value("backend", Json())).c_str(),
            scalar(d.value("state", Json())).c_str(), scalar(d.value("address", Json())).c_str());
    }
}

void addDevices(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    auto json = std::make_shared<bool>(false);
    CLI::App* devices =
        app.add_subcommand("devices", "The instruments and their state (devices.list)");
    devices->add_flag("--json", *json, "one line of JSON (with each device's info)");
    devices->callback([=] {
        *exitCode = runWithSession(*target, "devices", [&](Session& s) -> Status {
            auto list = s.call("devices.list");
            if (!list) return fail(std::move(list).error());
            if (*json) {
                std::cout << list->dump() << "\n";
            } else {
                printDevices(*list);
            }
            return ok();
        });
    });
}

struct StageMove {
    std::optional<double> delayFs;
    std::optional<double> positionUm;
    bool wait = true;
    bool json = false;
};

void addStage(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    CLI::App* stage = app.add_subcommand("stage", "The delay stage: move, get");
    stage->require_subcommand(1);

    auto move = std::make_shared<StageMove>();
    CLI::App* moveCmd = stage->add_subcommand("move", "Move to a delay or a position (stage.move)");
    auto* delay = moveCmd->add_option("--delay-fs", move->delayFs, "the delay to set, fs");
    auto* position = moveCmd->add_option("--position-um", move->positionUm, "or the position, um");
    delay->excludes(position);
    moveCmd->add_flag("--wait,!--no-wait", move->wait, "wait until it stands (default)");
    moveCmd->add_flag("--json", move->json, "one line of JSON");
    moveCmd->callback([=] {
        if (move->delayFs.has_value() == move->positionUm.has_value()) {
            *exitCode = report("stage move",
                               localError(ErrorCode::kInvalidParams,
                                          "give exactly one of --delay-fs and --position-um"));
            return;
        }
        Json p{{"wait", move->wait}};
        if (move->delayFs) p["delay_fs"] = *move->delayFs;
        if (move->positionUm) p["position_um"] = *move->positionUm;
        *exitCode = callAndPrint(*target, "stage move", "stage.move", p, kLongWait, move->json);
    });

    auto json = std::make_shared<bool>(false);
    CLI::App* get = stage->add_subcommand("get", "Where the stage is (stage.get)");
    get->add_flag("--json", *json, "one line of JSON");
    get->callback([=] {
        *exitCode =
            callAndPrint(*target, "stage get", "stage.get", Json::object(), kQuickWait, *json);
    });
}

struct SourceSet {
    std::optional<int> l1;
    std::optional<int> l2;
    std::optional<double> tauPs;
    std::optional<double> tau0Fs;
    std::optional<double> wavelengthNm;
    std::optional<double> beamRadiusUm;
    bool json = false;
};

void addSource(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    CLI::App* source = app.add_subcommand("source", "The light-spring source: set, get");
    source->require_subcommand(1);

    auto set = std::make_shared<SourceSet>();
    CLI::App* setCmd = source->add_subcommand(
        "set", "Describe the source for analysis (source.configure); unset values stay");
    setCmd->add_option("--l1", set->l1, "topological charge of arm 1");
    setCmd->add_option("--l2", set->l2, "topological charge of arm 2");
    setCmd->add_option("--tau-ps", set->tauPs, "chirped pulse width (FWHM), ps");
    setCmd->add_option("--tau0-fs", set->tau0Fs, "transform-limited pulse width, fs");
    setCmd->add_option("--wavelength-nm", set->wavelengthNm, "centre wavelength, nm");
    setCmd->add_option("--beam-radius-um", set->beamRadiusUm, "beam radius, um");
    setCmd->add_flag("--json", set->json, "one line of JSON");
    setCmd->callback([=] {
        Json p = Json::object();
        if (set->l1) p["l1"] = *set->l1;
        if (set->l2) p["l2"] = *set->l2;
        if (set->tauPs) p["tau_ps"] = *set->tauPs;
        if (set->tau0Fs) p["tau0_fs"] = *set->tau0Fs;
        if (set->wavelengthNm) p["wavelength_nm"] = *set->wavelengthNm;
        if (set->beamRadiusUm) p["beam_radius_um"] = *set->beamRadiusUm;
        if (p.empty()) {
            *exitCode = report("source set",
                               localError(ErrorCode::kInvalidParams,
                                          "nothing to set: give --l1, --l2, --tau-ps, --tau0-fs, "
                                          "--wavelength-nm or --beam-radius-um"));
            return;
        }
        *exitCode =
            callAndPrint(*target, "source set", "source.configure", p, kQuickWait, set->json);
    });

    auto json = std::make_shared<bool>(false);
    CLI::App* get = source->add_subcommand("get", "The source in force (source.get)");
    get->add_flag("--json", *json, "one line of JSON");
    get->callback([=] {
        *exitCode =
            callAndPrint(*target, "source get", "source.get", Json::object(), kQuickWait, *json);
    });
}

void addCalibrate(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    CLI::App* calibrate = app.add_subcommand(
        "calibrate", "Calibrations, in the lab's order: dark, then gain, sweep, psf and mask");
    calibrate->require_subcommand(1);
    auto frames = std::make_shared<std::optional<int>>();
    auto json = std::make_shared<bool>(false);
    struct Step {
        const char* name;
        const char* help;
        const char* frames;
    };
    const Step steps[] = {
        {"dark", "dark frame with the beam blocked (calibrate.dark)",
         "frames to average (cupd's default 16)"},
        {"gain", "sensor gain, MCP excess noise and read noise by photon transfer (calibrate.gain)",
         "frames per lamp level (cupd's default 4)"},
        {"sweep", "the streak's time axis from a pinhole and the etalon's pulse train (calibrate.sweep)",
         "frames of each kind (cupd's default 4)"},
        {"psf", "sensor PSF from a point source (calibrate.psf)",
         "frames to average (cupd's default 16)"},
        {"mask",
         "measured mask image under uniform light, registered by rotation, scale and shift "
         "(calibrate.mask)",
         "frames to average (cupd's default 16)"}};
    auto spacingPs = std::make_shared<std::optional<double>>();
    for (const auto& [name, help, framesHelp] : steps) {
        CLI::App* step = calibrate->add_subcommand(name, help);
        step->add_option("--frames", *frames, framesHelp);
        step->add_flag("--json", *json, "one line of JSON");
        const std::string stepName = name;
        if (stepName == "sweep") {
            step->add_option("--etalon-spacing-ps", *spacingPs,
                             "the etalon's pulse spacing (cupd's default: its config's etalon.spacing_ps)");
        }
        step->callback([=] {
            Json p = Json::object();
            if (*frames) p["frames"] = **frames;
            if (stepName == "sweep" && *spacingPs) p["etalon_spacing_ps"] = **spacingPs;
            *exitCode = callAndPrint(*target, "calibrate " + stepName, "calibrate." + stepName, p,
                                     kLongWait, *json);
        });
    }
}

}  // namespace

void addInstrumentCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    addDevices(app, target, exitCode);
    addStage(app, target, exitCode);
    addSource(app, target, exitCode);
    addCalibrate(app, target, exitCode);
}

}  // namespace cup::cupctl

// devices.*: the instruments as a list, one by one, and their connection.
#include <cup/daemon/app.h>

#include "../shot/acquisition.h"

namespace cup::daemon {

namespace s = proto::schema;
using proto::Params;
using proto::Role;

namespace {

proto::ParamSpec nameParam() {
    return {"name", s::oneOf({"camera", "streak", "dmd", "stage"}), true, "the device"};
}

}  // namespace

void App::registerDeviceMethods() {
    methods_.add({"devices.list", Role::kObserver, "Every configured instrument and its state", {},
                  {{"type", "array"}}},
                 [this](CallContext&, const Params&) -> Expected<Json> { return lab_->deviceList(); });
    methods_.add({"devices.get", Role::kObserver,
                  "One instrument with its desired settings and read-back values", {nameParam()},
                  s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     // Read-backs ask the instrument: on a reader, one read per device at a time.
                     const std::string name = p.at("name").get<std::string>();
                     return readInstrument(ctx, "devices.get " + name,
                                           [this, name] { return lab_->deviceDetail(name); });
                 });
    // Connecting, disconnecting and configuring talk to the instrument: they run as jobs, so
    // that they cannot interleave with a shot's or a sweep's device calls (−32003 naming the
    // running job, or a place in the queue with jobs.queue) and never hold the io thread.
    methods_.add({"devices.connect", Role::kOperator, "Connect an instrument (a job)", {nameParam()},
                  s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const std::string name = p.at("name").get<std::string>();
                     CUP_TRY(lab_->device(name));
                     return runJob(ctx, "devices.connect", p.raw(), true, [this, name](JobContext&) -> Expected<Json> {
                         auto d = lab_->device(name);
                         if (!d) return fail(std::move(d).error());
                         CUP_TRY((*d)->connect());
                         if (name == "camera") CUP_TRY(acquisition_->configureCameraForCup());
                         return lab_->deviceDetail(name);
                     });
                 });
    methods_.add({"devices.disconnect", Role::kOperator, "Disconnect an instrument (a job)",
                  {nameParam()}, s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const std::string name = p.at("name").get<std::string>();
                     CUP_TRY(lab_->device(name));
                     return runJob(ctx, "devices.disconnect", p.raw(), true, [this, name](JobContext&) -> Expected<Json> {
                         auto d = lab_->device(name);
                         if (!d) return fail(std::move(d).error());
                         if (name == "streak" && lab_->streak()->state() == drivers::DeviceState::kReady) {
                             (void)lab_->streak()->safeStop();  // MCP gain to 0 before letting go
                         }
                         (*d)->disconnect();
                         return lab_->deviceDetail(name);
                     });
                 });
    methods_.add({"devices.reconnect", Role::kOperator,
                  "Reconnect an instrument and re-apply its desired settings (a job)", {nameParam()},
                  s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const std::string name = p.at("name").get<std::string>();
                     CUP_TRY(lab_->device(name));
                     return runJob(ctx, "devices.reconnect", p.raw(), true, [this, name](JobContext&) -> Expected<Json> {
                         auto d = lab_->device(name);
                         if (!d) return fail(std::move(d).error());
                         auto report = (*d)->reconnect();
                         if (!report) return fail(std::move(report).error());
                         if (name == "camera") CUP_TRY(acquisition_->configureCameraForCup());
                         auto detail = lab_->deviceDetail(name);
                         if (!detail) return detail;
                         (*detail)["reapplied"] = report->reapplied;
                         return detail;
                     });
                 });
    methods_.add({"devices.configure", Role::kOperator,
                  "Change an instrument's settings (unknown or out-of-range ones are -32602; a job)",
                  {nameParam(), {"settings", s::object(), true, "the settings to change"}},
                  s::object()},
                 [this](CallContext& ctx, const Params& p) -> Expected<Json> {
                     const std::string name = p.at("name").get<std::string>();
                     CUP_TRY(lab_->device(name));
                     Json settings = p.at("settings");
                     return runJob(ctx, "devices.configure", p.raw(), true,
                                   [this, name, settings](JobContext&) -> Expected<Json> {
                                       auto result = lab_->configureDevice(name, settings);
                                       if (result && name == "streak") {
                                           // What the operator sets in Operate mode is what shots use from now on.
                                           const auto desired = lab_->streak()->desired();
                                           if (desired.mode == drivers::StreakMode::kOperate) {
                                               acquisition_->setOperateSettings(desired);
                                           }
                                       }
                                       return result;
                                   });
                 });
}

}  // namespace cup::daemon

// The cupctl commands about the daemon itself: status, methods, call, events.
#include <cstdio>
#include <iostream>
#include <memory>

#include "commands.h"
#include "output.h"
#include "session.h"

namespace cup::cupctl {

void addDaemonCommands(CLI::App& app, const std::shared_ptr<Target>& target, int* exitCode) {
    auto json = std::make_shared<bool>(false);
    CLI::App* status = app.add_subcommand("status", "What the daemon is doing (system.status)");
    status->add_flag("--json", *json, "one line of JSON");
    status->callback([=] {
        *exitCode = runWithSession(*target, "status", [&](Session& s) -> Status {
            auto result = s.call("system.status");
            if (!result) return fail(std::move(result).error());
            std::cout << (*json ? result->dump() : result->dump(2)) << "\n";
            return ok();
        });
    });

    CLI::App* methods = app.add_subcommand("methods", "Every method the daemon offers");
    methods->callback([=] {
        *exitCode = runWithSession(*target, "methods", [&](Session& s) -> Status {
            auto list = s.call("system.methods");
            if (!list) return fail(std::move(list).error());
            for (const auto& m : *list) {
                if (!m.is_object()) continue;
                std::printf("%-24s %-9s %s\n", scalar(m.value("name", Json())).c_str(),
                            scalar(m.value("role", Json())).c_str(),
                            scalar(m.value("description", Json())).c_str());
            }
            return ok();
        });
    });

    auto method = std::make_shared<std::string>();
    auto params = std::make_shared<std::string>();
    CLI::App* call =
        app.add_subcommand("call", "Call any method: cupctl call METHOD [JSON-PARAMS]");
    call->add_option("method", *method, "method name, e.g. system.info")->required();
    call->add_option("params", *params, "params as a JSON object or array");
    call->add_flag("--json", *json, "one line of JSON");
    call->callback([=] {
        Json p = Json::object();
        if (!params->empty()) {
            p = Json::parse(*params, nullptr, false);
            if (p.is_discarded() || !(p.is_object() || p.is_array())) {
                *exitCode = report("call", localError(ErrorCode::kInvalidParams,
                                                      "params must be a JSON object or array, "
                                                      "e.g. '{\"name\":\"stage\"}'; got " +
                                                          *params));
                return;
            }
        }
        *exitCode = runWithSession(*target, "call " + *method, [&](Session& s) -> Status {
            auto result = s.call(*method, p, kLongWait);
            if (!result) return fail(std::move(result).error());
            std::cout << (*json ? result->dump() : result->dump(2)) << "\n";
            return ok();
        });
    });

    auto topics = std::make_shared<std::vector<std::string>>();
    CLI::App* events = app.add_subcommand(
        "events", "Follow the event stream, one JSON line per event (Ctrl-C to stop)");
    events->add_option("topics", *topics, "topics to follow (default: all)");
    events->callback([=] {
        *exitCode = runWithSession(*target, "events", [&](Session& s) -> Status {
            const Json wanted = topics->empty() ? Json::array({"*"}) : Json(*topics);
            auto sub = s.call("events.subscribe", Json{{"topics", wanted}});
            if (!sub) return fail(std::move(sub).error());
            for (;;) {
                // An idle stream is no failure: keep waiting, whatever --timeout says.
                auto e = s.nextEvent(Seconds(3600));
                if (!e) {
                    if (client::isTransportError(e.error()) &&
                        e.error().code == ErrorCode::kTimeout) {
                        continue;
                    }
                    return fail(std::move(e).error());
                }
                std::cout << e->value("params", Json()).dump() << std::endl;
            }
        });
    });
}

}  // namespace cup::cupctl

#include "session.h"

#include <cctype>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

namespace cup::cupctl {

namespace {

using client::RpcClient;

Expected<RpcClient> connectTo(const Target& target) {
    if (!target.unixPath.empty()) return RpcClient::connectUnix(target.unixPath);
    std::string host = "127.0.0.1";
    std::uint16_t port = 7287;
    if (!target.connect.empty()) {
        const auto colon = target.connect.rfind(':');
        const auto bad = [&] {
            return localError(
                ErrorCode::kInvalidParams,
                "--connect wants HOST:PORT (e.g. 127.0.0.1:7287), got '" + target.connect + "'");
        };
        if (colon == std::string::npos || colon == 0) return bad();
        host = target.connect.substr(0, colon);
        // [::1]:7287 — getaddrinfo wants the address without its brackets.
        if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
            host = host.substr(1, host.size() - 2);
        }
        const std::string digits = target.connect.substr(colon + 1);
        if (digits.empty() || digits.size() > 5 ||
            digits.find_first_not_of("0123456789") != std::string::npos) {
            return bad();
        }
        const long value = std::stol(digits);
        if (value < 1 || value > 65535) return bad();
        port = static_cast<std::uint16_t>(value);
    }
    return RpcClient::connectTcp(host, port);
}

Expected<std::string> readToken(const std::string& path) {
    std::ifstream in(path);
    if (!in) return localError(ErrorCode::kInvalidParams, "cannot read --token-file " + path);
    std::string token;
    std::getline(in, token);
    while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) {
        token.pop_back();
    }
    if (token.empty()) {
        return localError(ErrorCode::kInvalidParams, "--token-file " + path + " is empty");
    }
    return token;
}

bool isLocal(const Error& e) { return e.data.count("origin") != 0; }

std::string detailValue(const Error& e, const std::string& key) {
    const auto it = e.data.find(key);
    return it == e.data.end() ? std::string() : toString(it->second);
}

// What was wrong and what to do, for each code of API.md.
struct Advice {
    std::string what;
    std::string todo;
};

Advice adviceFor(const Error& e) {
    switch (e.code) {
        case ErrorCode::kParseError:
            return {"cupd could not parse the request as JSON",
                    "check the JSON given to `cupctl call` (quote it for the shell: '{\"k\": 1}')"};
        case ErrorCode::kInvalidRequest:
            return {"cupd rejected the request's form",
                    "params must be a JSON object or array, and a request line must stay under "
                    "cupd's line limit"};
        case ErrorCode::kMethodNotFound:
            return {"cupd has no method '" + detailValue(e, "method") + "'",
                    "`cupctl methods` lists what this daemon offers (an older cupd may lack it)"};
        case ErrorCode::kInvalidParams: {
            const std::string field = detailValue(e, "field");
            return {field.empty() ? "a parameter is missing, unknown or out of range"
                                  : "parameter '" + field + "' is missing, unknown or out of range",
                    "fix the value as the detail says (expected/got); `cupctl methods` shows each "
                    "method's parameters"};
        }
        case ErrorCode::kInternal:
            return {"cupd failed inside",
                    "this is a daemon bug: keep cupd's log and report it with the message below"};
        case ErrorCode::kDeviceUnavailable: {
            const std::string device = detailValue(e, "device");
            return {
                (device.empty() ? std::string("a device") : "device '" + device + "'") +
                    " is disconnected or not configured",
                "check its power and cable and `cupctl devices`, then reconnect it: cupctl call "
                "devices.reconnect '{\"name\":\"" +
                    (device.empty() ? std::string("DEVICE") : device) + "\"}'"};
        }
        case ErrorCode::kDeviceFault: {
            const std::string device = detailValue(e, "device");
            return {(device.empty() ? std::string("a device") : "device '" + device + "'") +
                        " answered with an error or timed out",
                    "see the detail for what it said; `cupctl devices` shows its state, and "
                    "cupctl call devices.reconnect '{\"name\":\"" +
                        (device.empty() ? std::string("DEVICE") : device) +
                        "\"}' re-applies its settings; then retry"};
        }
        case ErrorCode::kBusy: {
            const std::string job = detailValue(e, "job_id");
            std::string what = "another job holds the devices";
            if (!job.empty()) what += " (job " + job + ")";
            return {what,
                    "wait for it to finish (`cupctl status`), or cancel it: cupctl call "
                    "jobs.cancel '{\"job_id\":\"" +
                        (job.empty() ? std::string("JOB") : job) + "\"}'"};
        }
        case ErrorCode::kNotFound:
            return {"no such shot, sweep, job or file",
                    "`cupctl shots` lists the stored shots; check the id"};
        case ErrorCode::kUnauthorized:
            return {"this connection may not call that method",
                    "connect from a trusted network or over the Unix socket (--unix), or log in "
                    "with --token-file PATH (the token file named by cupd's access.token_file)"};
        case ErrorCode::kTimeout:
            return {"the call's deadline passed inside cupd",
                    "retry; for a shot, allow more time (--timeout-s) or fewer --iterations"};
        case ErrorCode::kInvalidState:
            return {"that is not possible in the current state",
                    "`cupctl status` shows what the daemon and its devices are doing"};
        case ErrorCode::kLimitExceeded:
            return {"the request goes beyond a configured bound",
                    "ask for less (the detail names the limit and what was requested)"};
        case ErrorCode::kAborted:
            return {"the job was aborted or cancelled by a client",
                    "run it again if that was not meant to happen"};
        case ErrorCode::kLocked: {
            const std::string owner = detailValue(e, "owner");
            std::string what = "another client holds the bench lock";
            if (!owner.empty()) what += " ('" + owner + "')";
            return {what,
                    "wait until it calls lock.release; an admin (the Unix socket, with "
                    "access.unix_role admin) can run cupctl call lock.force_release"};
        }
    }
    return {"error " + std::to_string(static_cast<int>(e.code)) + ", unknown to this cupctl",
            "see cupd's message below; this cupctl may be older than the daemon"};
}

Advice transportAdvice(const Error& e) {
    const std::string kind = detailValue(e, "transport");
    if (kind == "timeout") {
        return {"no answer from cupd in time",
                "the daemon may still be working (`cupctl status`); wait longer with --timeout "
                "SECONDS"};
    }
    if (kind == "protocol") {
        return {"cupd sent something cupctl does not read (a line too long, or nested too deeply)",
                "check that --connect or --unix points at cupd and not another service; if it "
                "does, keep cupd's log and report it with the detail above"};
    }
    if (kind == "connect") {
        return {"cannot reach cupd",
                "start it (./scripts/run), or point cupctl at it with --connect HOST:PORT or "
                "--unix PATH"};
    }
    return {"the connection to cupd was lost",
            "cupd may have stopped or restarted: check it, then retry"};
}

}  // namespace

Expected<Session> Session::open(const Target& target) {
    auto client = connectTo(target);
    if (!client) return fail(std::move(client).error());
    Session session(std::move(*client), target);
    if (!target.tokenFile.empty()) {
        auto token = readToken(target.tokenFile);
        if (!token) return fail(std::move(token).error());
        auto login = session.call("auth.login", Json{{"token", *token}});
        if (!login) return fail(std::move(login).error());
    }
    return session;
}

client::Milliseconds Session::deadline(Seconds wait) const {
    const double s = timeoutS_ ? *timeoutS_ : wait.count();
    return client::Milliseconds(static_cast<std::int64_t>(std::ceil(std::min(s, 1e7) * 1000)));
}

Expected<Json> Session::call(const std::string& method, Json params, Seconds wait,
                             const client::EventHandler& onEvent) {
    return client_.call(method, std::move(params), deadline(wait), onEvent);
}

Expected<Json> Session::nextEvent(Seconds wait) { return client_.nextEvent(deadline(wait)); }

int runWithSession(const Target& target, const std::string& command,
                   const std::function<Status(Session&)>& body) {
    auto session = Session::open(target);
    if (!session) return report(command, session.error());
    auto done = body(*session);
    if (!done) return report(command, done.error());
    return kExitOk;
}

Error localError(ErrorCode code, std::string message) {
    Error e{code, std::move(message), {}};
    e.data["origin"] = std::string("cupctl");
    return e;
}

int exitStatusFor(const Error& e) {
    if (client::isTransportError(e)) {
        const std::string kind = detailValue(e, "transport");
        if (kind == "protocol") return kExitFailure;  // a reply it cannot use, as a malformed one
        return kind == "timeout" ? kExitTimeout : kExitUnreachable;
    }
    switch (e.code) {
        case ErrorCode::kParseError:
        case ErrorCode::kInvalidRequest:
        case ErrorCode::kMethodNotFound:
        case ErrorCode::kInvalidParams:
        case ErrorCode::kLimitExceeded:
            return kExitBadInput;
        case ErrorCode::kInternal:
            return kExitFailure;
        case ErrorCode::kDeviceUnavailable:
        case ErrorCode::kDeviceFault:
            return kExitDevice;
        case ErrorCode::kBusy:
        case ErrorCode::kLocked:
            return kExitBenchTaken;
        case ErrorCode::kNotFound:
            return kExitNotFound;
        case ErrorCode::kUnauthorized:
            return kExitUnauthorized;
        case ErrorCode::kTimeout:
            return kExitTimeout;
        case ErrorCode::kInvalidState:
            return kExitInvalidState;
        case ErrorCode::kAborted:
            return kExitAborted;
    }
    return kExitFailure;
}

int report(const std::string& command, const Error& e) {
    std::ostringstream out;
    out << "cupctl " << command << ": ";
    if (isLocal(e)) {
        out << e.message << "\n";
    } else {
        const bool transport = client::isTransportError(e);
        const Advice advice = transport ? transportAdvice(e) : adviceFor(e);
        out << advice.what;
        if (!transport) {
            out << " [" << errorCodeName(e.code) << " " << static_cast<int>(e.code) << "]";
        }
        out << "\n  " << (transport ? "detail" : "cupd says") << ": " << e.message << "\n";
        std::string detail;
        for (const auto& [key, value] : e.data) {
            // `name` repeats the code's name; `transport` is the client's own marker.
            if (key == "name" || key == "transport") continue;
            if (!detail.empty()) detail += ", ";
            detail += key + "=" + toString(value);
        }
        if (!detail.empty()) out << "  data: " << detail << "\n";
        out << "  what to do: " << advice.todo << "\n";
    }
    std::cerr << out.str() << std::flush;
    return exitStatusFor(e);
}

std::string exitStatusHelp() {
    return "Exit status:\n"
           "   0  ok\n"
           "   1  cupd failed inside (-32603), or cupctl could not finish (e.g. a file)\n"
           "   2  bad input: usage, parse error, invalid request, unknown method, invalid\n"
           "      params, limit exceeded (-32700 -32600 -32601 -32602 -32008)\n"
           "   3  cupd unreachable: no connection, or it was lost\n"
           "   4  device unavailable or faulty (-32001 -32002)\n"
           "   5  bench taken: busy with a job, or locked by another client (-32003 -32050)\n"
           "   6  not found (-32004)\n"
           "   7  unauthorized (-32005): use --unix, a trusted network, or --token-file\n"
           "   8  timed out: cupd's deadline (-32006), or no answer within --timeout\n"
           "   9  invalid state (-32007)\n"
           "  10  aborted or cancelled (-32009)\n";
}

}  // namespace cup::cupctl

#pragma once
// A child process for the cupd-sim tests: started with its arguments, its stdout and stderr
// read together, waited on with deadlines (never a sleep), stopped with a signal and killed
// if it outlives its deadline.

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace cup::test {

class ChildProcess {
public:
    explicit ChildProcess(std::vector<std::string> argv);
    ~ChildProcess();  // SIGKILL if still running
    ChildProcess(const ChildProcess&) = delete;
    ChildProcess& operator=(const ChildProcess&) = delete;

    bool started() const { return pid_ > 0 || exitCode_ != kRunning; }
    // Until `text` shows in the output (true) or the process exits or the deadline passes.
    bool waitForOutput(const std::string& text, std::chrono::milliseconds timeout);
    // The exit status once it exits within `timeout`; -1 killed by a signal, -2 still running.
    int waitExit(std::chrono::milliseconds timeout);
    int signalAndWait(int signal, std::chrono::milliseconds timeout);
    std::string output();

private:
    static constexpr int kRunning = -3;
    void readAvailable(int timeoutMs);
    bool reap(bool block);

    pid_t pid_ = -1;
    int outFd_ = -1;
    int exitCode_ = kRunning;
    std::string output_;
};

}  // namespace cup::test

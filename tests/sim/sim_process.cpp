#include "sim_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

namespace cup::test {

using Clock = std::chrono::steady_clock;

ChildProcess::ChildProcess(std::vector<std::string> argv) {
    int pipeFds[2];
    if (::pipe2(pipeFds, O_CLOEXEC) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
        ::dup2(pipeFds[1], 1);
        ::dup2(pipeFds[1], 2);
        std::vector<char*> args;
        for (auto& a : argv) args.push_back(a.data());
        args.push_back(nullptr);
        ::execv(args[0], args.data());
        ::_exit(127);
    }
    ::close(pipeFds[1]);
    outFd_ = pipeFds[0];
}

ChildProcess::~ChildProcess() {
    if (pid_ > 0) {
        ::kill(pid_, SIGKILL);
        reap(true);
    }
    if (outFd_ >= 0) ::close(outFd_);
}

void ChildProcess::readAvailable(int timeoutMs) {
    if (outFd_ < 0) {
        ::poll(nullptr, 0, timeoutMs);  // output closed: only pace the caller's wait for exit
        return;
    }
    pollfd p{outFd_, POLLIN, 0};
    while (::poll(&p, 1, timeoutMs) > 0) {
        char buffer[4096];
        const ssize_t n = ::read(outFd_, buffer, sizeof buffer);
        if (n <= 0) {
            ::close(outFd_);
            outFd_ = -1;
            return;
        }
        output_.append(buffer, static_cast<std::size_t>(n));
        timeoutMs = 0;
    }
}

bool ChildProcess::reap(bool block) {
    if (pid_ <= 0) return true;
    int status = 0;
    if (::waitpid(pid_, &status, block ? 0 : WNOHANG) != pid_) return false;
    pid_ = -1;
    exitCode_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return true;
}

bool ChildProcess::waitForOutput(const std::string& text, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (output_.find(text) == std::string::npos) {
        if (reap(false)) {
            readAvailable(0);
            return output_.find(text) != std::string::npos;
        }
        if (Clock::now() >= deadline) return false;
        readAvailable(20);  // returns at once when output arrives
    }
    return true;
}

int ChildProcess::waitExit(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (!reap(false)) {
        if (Clock::now() >= deadline) return -2;
        readAvailable(20);
    }
    readAvailable(0);
    return exitCode_;
}

int ChildProcess::signalAndWait(int signal, std::chrono::milliseconds timeout) {
    if (pid_ > 0) ::kill(pid_, signal);
    return waitExit(timeout);
}

std::string ChildProcess::output() {
    readAvailable(0);
    return output_;
}

}  // namespace cup::test

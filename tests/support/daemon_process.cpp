#include "daemon_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "test_paths.h"

namespace cup::test {

namespace fs = std::filesystem;

TempDir::TempDir() {
    std::string pattern = (fs::temp_directory_path() / "cup-test-XXXXXX").string();
    char* made = ::mkdtemp(pattern.data());
    path_ = made ? std::string(made) : std::string();
}

TempDir::~TempDir() {
    std::error_code ignored;
    if (!path_.empty()) fs::remove_all(path_, ignored);
}

DaemonProcess::DaemonProcess(nlohmann::json overrides, std::vector<std::string> extraArgs)
    : extraArgs_(std::move(extraArgs)) {
    std::ifstream in(sourceDir() + "/config/sim.json");
    std::stringstream text;
    text << in.rdbuf();
    config_ = nlohmann::json::parse(text.str(), nullptr, false, true);
    // Tests that want the start-up calibration say so; the others start in a fraction of the
    // time without it.
    if (config_.contains("sim")) config_["sim"]["calibrate_at_start"] = false;
    config_.merge_patch(overrides);
    std::string pattern = (fs::temp_directory_path() / "cupd-test-XXXXXX").string();
    workDir_ = ::mkdtemp(pattern.data());
    dataDir_ = workDir_ + "/data";
    configPath_ = workDir_ + "/config.json";
}

DaemonProcess::~DaemonProcess() {
    if (pid_ > 0) stop(std::chrono::milliseconds(5000));
    if (outFd_ >= 0) ::close(outFd_);
    std::error_code ignored;
    fs::remove_all(workDir_, ignored);
}

bool DaemonProcess::start(std::chrono::milliseconds timeout) {
    config_["listen"] = "127.0.0.1:0";
    config_["data_dir"] = dataDir_;
    std::ofstream(configPath_) << config_.dump(2);
    int pipeFds[2];
    if (::pipe2(pipeFds, O_CLOEXEC) != 0) return false;
    std::vector<std::string> args = {binDir() + "/cupd", "--config", configPath_};
    args.insert(args.end(), extraArgs_.begin(), extraArgs_.end());
    pid_ = ::fork();
    if (pid_ == 0) {
        ::dup2(pipeFds[1], 1);
        ::dup2(pipeFds[1], 2);
        if (openFileLimit_ > 0) {
            const rlimit limit{openFileLimit_, openFileLimit_};
            ::setrlimit(RLIMIT_NOFILE, &limit);
        }
        std::vector<char*> argv;
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        ::chdir(workDir_.c_str());
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    ::close(pipeFds[1]);
    outFd_ = pipeFds[0];
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    const std::size_t newOutput = output_.size();  // a restart must not read the last run's port
    const std::regex listening(R"(cupd listening on [0-9.]+:([0-9]+))");  // not a simulator's line
    while (std::chrono::steady_clock::now() < deadline) {
        readAvailable(100);
        std::smatch m;
        const std::string fresh = output_.substr(newOutput);
        if (std::regex_search(fresh, m, listening)) {
            port_ = static_cast<std::uint16_t>(std::stoi(m[1].str()));
            return true;
        }
        int status = 0;
        if (::waitpid(pid_, &status, WNOHANG) == pid_) {
            pid_ = -1;
            exitStatus_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
            readAvailable(0);
            return false;
        }
    }
    return false;
}

void DaemonProcess::readAvailable(int timeoutMs) {
    if (outFd_ < 0) return;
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

std::string DaemonProcess::output() {
    readAvailable(0);
    return output_;
}

int DaemonProcess::waitExit(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (pid_ > 0 && std::chrono::steady_clock::now() < deadline) {
        int status = 0;
        const pid_t r = ::waitpid(pid_, &status, WNOHANG);
        if (r == pid_) {
            pid_ = -1;
            return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        }
        readAvailable(50);  // also paces the loop: returns after 50 ms without output
    }
    return pid_ > 0 ? -2 : -1;
}

int DaemonProcess::stop(std::chrono::milliseconds timeout) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    const int status = waitExit(timeout);
    if (status == -2) kill9();
    return status;
}

void DaemonProcess::kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
}

}  // namespace cup::test

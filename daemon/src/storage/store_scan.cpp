#include "store_scan.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <system_error>

#include <unistd.h>

#include "shot_file_reader.h"
#include "shot_id.h"

namespace cup::daemon::storage {
namespace {

namespace fs = std::filesystem;

// Checks that the folder exists (creating it) and that we may add files to it.
void checkFolder(const fs::path& shotsDir, StoreOpenReport& report) {
    std::error_code ec;
    fs::create_directories(shotsDir, ec);
    if (ec) {
        report.writable = false;
        report.problems.push_back("cannot create " + shotsDir.string() + ": " + ec.message());
        return;
    }
    if (!fs::is_directory(shotsDir, ec)) {
        report.writable = false;
        report.problems.push_back(shotsDir.string() + " is not a directory");
        return;
    }
    if (::access(shotsDir.c_str(), W_OK | X_OK) != 0) {
        report.writable = false;
        report.problems.push_back(shotsDir.string() + " is not writable: " + std::strerror(errno));
    }
}

// A name in incomplete/ that is not taken yet: "x.h5.tmp", then "x.h5.tmp.1", …
fs::path freeName(const fs::path& folder, const std::string& name) {
    fs::path candidate = folder / name;
    std::error_code ec;
    for (int n = 1; fs::exists(candidate, ec) && n < 10000; ++n) {
        candidate = folder / (name + "." + std::to_string(n));
    }
    return candidate;
}

void moveAside(const fs::path& file, const fs::path& shotsDir, StoreOpenReport& report) {
    report.incomplete.push_back(file.string());
    const fs::path folder = shotsDir / kIncompleteFolder;
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (!ec) fs::rename(file, freeName(folder, file.filename().string()), ec);
    if (ec) {
        report.problems.push_back("cannot move " + file.string() + " to " + folder.string() + ": " +
                                  ec.message() + " (it will be reported again)");
    }
}

}  // namespace

ScannedShots scanShotsFolder(const fs::path& shotsDir) {
    ScannedShots out;
    auto& report = out.report;
    checkFolder(shotsDir, report);

    std::vector<fs::path> files;
    std::error_code ec;
    for (fs::directory_iterator it(shotsDir, ec), end; !ec && it != end; it.increment(ec)) {
        std::error_code typeEc;
        if (it->is_regular_file(typeEc)) files.push_back(it->path());
    }
    if (ec && fs::exists(shotsDir)) {
        report.problems.push_back("cannot list " + shotsDir.string() + ": " + ec.message());
    }
    std::sort(files.begin(), files.end());

    struct Recon {
        fs::path file;
        ClassifiedName name;
    };
    std::vector<Recon> recons;
    for (const auto& file : files) {
        const ClassifiedName name = classifyFileName(file.filename().string());
        switch (name.kind) {
            case FileKind::kIncomplete: {
                const std::string stem = file.filename().string();
                out.ids.push_back(stem.substr(0, stem.find('.')));
                moveAside(file, shotsDir, report);
                break;
            }
            case FileKind::kBadName:
                report.unreadable.push_back(
                    "cannot read " + file.string() +
                    ": not a shot file name (<id>.h5 or <id>.recon-<k>.h5, the id letters, digits, "
                    "'-' and '_')");
                break;
            case FileKind::kShot: {
                // Taken even if unreadable: a new shot must not overwrite the evidence.
                out.ids.push_back(name.shotId);
                auto summary = readShotSummary(file);
                if (!summary) {
                    report.unreadable.push_back(summary.error().message);
                    break;
                }
                // The file name is the id the shot is addressed by.
                (*summary)["shot_id"] = name.shotId;
                out.index.addShot(name.shotId, ShotEntry{file, std::move(*summary), {}});
                break;
            }
            case FileKind::kRecon:
                recons.push_back({file, name});
                break;
            case FileKind::kOther:
                break;
        }
    }
    for (const auto& r : recons) {
        auto summary = readShotSummary(r.file);
        if (!summary) {
            report.unreadable.push_back(summary.error().message);
            continue;
        }
        if (!out.index.addRecon(r.name.shotId, ReconEntry{r.name.recon, r.file, *summary})) {
            report.problems.push_back(r.file.string() + " is a reconstruction of shot " +
                                      r.name.shotId + ", which is not there: not listed");
        }
        out.ids.push_back(r.name.shotId);
    }
    report.shots = out.index.size();
    return out;
}

}  // namespace cup::daemon::storage

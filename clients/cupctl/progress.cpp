#include "progress.h"

#include <algorithm>

#include "output.h"

namespace cup::cupctl {

namespace {

constexpr int kBarWidth = 30;

std::string shotName(const nlohmann::json& data) {
    return data.contains("shot_id") ? "shot " + scalar(data["shot_id"]) : std::string("shot");
}

}  // namespace

void ShotProgress::onEvent(const nlohmann::json& event) {
    const nlohmann::json& params = event.value("params", nlohmann::json::object());
    if (!params.is_object() || params.value("topic", nlohmann::json()) != "shot.progress") return;
    const nlohmann::json data = params.value("data", nlohmann::json::object());
    if (!data.is_object()) return;
    const nlohmann::json stageValue = data.value("stage", nlohmann::json());
    const std::string stage = stageValue.is_string() ? stageValue.get<std::string>() : "working";
    if (terminal_) {
        stage_ = stage;
        drawBar(data);
        return;
    }
    if (stage == stage_) return;
    stage_ = stage;
    out_ << shotName(data) << ": " << stage;
    if (data.contains("total") && data["total"].is_number_integer()) {
        out_ << " (" << data["total"].get<long long>() << " iterations)";
    }
    out_ << "\n" << std::flush;
}

void ShotProgress::drawBar(const nlohmann::json& data) {
    std::string line = shotName(data) + "  " + stage_;
    const nlohmann::json iteration = data.value("iteration", nlohmann::json());
    const nlohmann::json total = data.value("total", nlohmann::json());
    if (iteration.is_number() && total.is_number() && total.get<double>() > 0) {
        const double fraction = std::clamp(iteration.get<double>() / total.get<double>(), 0.0, 1.0);
        const int filled = static_cast<int>(fraction * kBarWidth + 0.5);
        line += "  [" + std::string(static_cast<std::size_t>(filled), '#') +
                std::string(static_cast<std::size_t>(kBarWidth - filled), '.') + "] " +
                scalar(iteration) + "/" + scalar(total);
        if (data.contains("residual")) line += "  residual " + number(data["residual"], 3);
    }
    // \r and "erase to end of line" redraw in place.
    out_ << "\r\033[K" << line << std::flush;
    barShown_ = true;
}

void ShotProgress::finish() {
    if (barShown_) out_ << "\r\033[K" << std::flush;
    barShown_ = false;
}

}  // namespace cup::cupctl

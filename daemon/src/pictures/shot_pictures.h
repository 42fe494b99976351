#pragma once
// A shot's three pictures (API.md shot.data items `montage`, `angles`, `streak`): which a shot
// has (from its summary), what they are drawn from, where they live on disk
// (DATA_DIR/shots/<id>.<item>.png beside <id>.h5) and drawing one. Pure functions; thread-safe.

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/daemon/shot_store.h>

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cup::daemon::pictures {

enum class PictureItem { kMontage, kAngles, kStreak };
inline constexpr std::array<PictureItem, 3> kPictureItems{
    PictureItem::kMontage, PictureItem::kAngles, PictureItem::kStreak};

std::string_view itemName(PictureItem item);  // "montage" / "angles" / "streak"
std::optional<PictureItem> parseItem(std::string_view name);

// "<shotId>.<item>.png"
std::string pictureFileName(const std::string& shotId, PictureItem item);

// Everything the three pictures are drawn from. Cheap to move, not to copy (the cube).
struct ShotPictureInput {
    std::string shotId;
    nlohmann::json summary;             // the shot summary (delay, reconstruction, analysis)
    std::optional<core::Cube> cube;     // the reconstruction, if there was one
    std::optional<core::Image> streak;  // the dark-subtracted sensor frame
    std::vector<double> timesPs, anglesDeg;
};

// From a stored shot (shot.data drawing on demand): subtracts the stored dark frame, if any.
Expected<ShotPictureInput> pictureInputFromRecord(ShotRecord record);

// Whether a shot with this summary has the picture: not_found, saying why, for a montage of
// a shot taken without reconstruction, or angles without analysis (or without measured
// angles: the reconstruction route found no petals).
Status pictureAvailable(const std::string& shotId, const nlohmann::json& summary, PictureItem item);

Expected<std::vector<std::uint8_t>> renderPicture(const ShotPictureInput& input, PictureItem item);

}  // namespace cup::daemon::pictures

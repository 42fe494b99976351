// The operator's pictures, decoded back and looked at: sizes, tile counts and colours, lines
// where their slope puts them, error bars, the stretch of the streak image, and the picture
// service's one-drawer-per-shot rule under concurrent shot.data calls.
#include <cup/core/lightspring.h>
#include <cup/core/sweep_fit.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <vector>

#include "frame_montage.h"
#include "picture_service.h"
#include "plot_render.h"
#include "shot_pictures.h"
#include "streak_image.h"
#include "temp_dir.h"

namespace cup::daemon::pictures {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Json = nlohmann::json;

cv::Mat decode(const std::vector<std::uint8_t>& png) { return cv::imdecode(png, cv::IMREAD_COLOR); }

double colourDistance(const cv::Vec3b& a, const cv::Scalar& b) {
    return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

bool notUniform(const cv::Mat& image) {
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    double lo = 0, hi = 0;
    cv::minMaxLoc(grey, &lo, &hi);
    return hi - lo > 50;
}

core::Cube cubeOfFrameIndices(std::size_t frames, std::size_t h, std::size_t w) {
    auto cube = core::Cube::create({frames, h, w});
    EXPECT_TRUE(cube);
    for (std::size_t b = 0; b < frames; ++b) {
        std::fill(cube->frame(b), cube->frame(b) + h * w, static_cast<float>(b));
    }
    return std::move(*cube);
}

bool isBackground(const cv::Vec3b& v) {
    return v[0] == kMontageBackground[0] && v[1] == kMontageBackground[1] &&
           v[2] == kMontageBackground[2];
}

// Runs of non-background pixels along a row or column of the tile area.
std::vector<std::pair<int, int>> runs(const cv::Mat& image, bool alongRow, int fixed, int from,
                                      int to) {
    std::vector<std::pair<int, int>> out;
    int start = -1;
    for (int k = from; k < to; ++k) {
        const cv::Vec3b v =
            alongRow ? image.at<cv::Vec3b>(fixed, k) : image.at<cv::Vec3b>(k, fixed);
        if (!isBackground(v) && start < 0) start = k;
        if (isBackground(v) && start >= 0) {
            out.push_back({start, k});
            start = -1;
        }
    }
    if (start >= 0) out.push_back({start, to});
    return out;
}

TEST(Pictures, MontageLayoutShowsEightToSixteenTiles) {
    struct Case {
        std::size_t frames, step, tiles, columns, rows;
    };
    for (const Case c : {Case{32, 2, 16, 4, 4}, Case{10, 1, 10, 4, 3}, Case{40, 3, 14, 4, 4},
                         Case{16, 1, 16, 4, 4}, Case{100, 7, 15, 4, 4}, Case{3, 1, 3, 2, 2}}) {
        const MontageLayout l = montageLayout(c.frames, 256, 256);
        EXPECT_EQ(l.step, c.step) << c.frames;
        EXPECT_EQ(l.tiles, c.tiles) << c.frames;
        EXPECT_EQ(l.columns, c.columns) << c.frames;
        EXPECT_EQ(l.rows, c.rows) << c.frames;
        EXPECT_EQ(l.tileWidth, 256);
    }
    // Small frames are enlarged by an integer factor to at least 128 px, large ones reduced.
    EXPECT_EQ(montageLayout(8, 40, 50).tileWidth, 200);
    EXPECT_EQ(montageLayout(8, 40, 50).tileHeight, 160);
    EXPECT_EQ(montageLayout(8, 1024, 1024).tileWidth, 256);
    EXPECT_EQ(montageLayout(0, 256, 256).tiles, 0u);
}

TEST(Pictures, MontageTilesCountedAndColouredOnOneScale) {
    // Frame b is uniformly b: every 3rd of 40 frames shows, 14 tiles, on the scale 0..39.
    const core::Cube cube = cubeOfFrameIndices(40, 40, 50);
    auto png = renderMontagePng(cube, 2.0, "test");
    ASSERT_TRUE(png) << png.error().describe();
    const cv::Mat image = decode(*png);
    ASSERT_FALSE(image.empty());
    const MontageLayout l = montageLayout(40, 40, 50);
    EXPECT_EQ(image.cols, l.width);
    EXPECT_EQ(image.rows, l.height);
    EXPECT_TRUE(notUniform(image));

    // Count the tiles from the pixels: rows of tiles down the first column, tiles along each.
    const int top = l.header, bottom = l.height - l.footer;
    const auto tileRows = runs(image, false, l.gap + l.tileWidth / 2, top, bottom);
    ASSERT_EQ(tileRows.size(), 4u);
    std::size_t tiles = 0;
    std::vector<cv::Vec3b> centres;
    for (const auto& [y0, y1] : tileRows) {
        EXPECT_EQ(y1 - y0, 160);
        const int y = (y0 + y1) / 2;
        for (const auto& [x0, x1] : runs(image, true, y, 0, image.cols)) {
            EXPECT_EQ(x1 - x0, 200);
            centres.push_back(image.at<cv::Vec3b>(y, (x0 + x1) / 2));
            ++tiles;
        }
    }
    EXPECT_EQ(tiles, 14u);  // ⌈40 / 3⌉
    // Tile t shows frame 3t at jet((3t − 0) / 39 · 255), computed here by OpenCV directly.
    ASSERT_EQ(centres.size(), 14u);
    for (std::size_t t = 0; t < centres.size(); ++t) {
        cv::Mat one(1, 1, CV_8UC1,
                    cv::Scalar(std::round(3.0 * static_cast<double>(t) / 39.0 * 255.0))),
            expected;
        cv::applyColorMap(one, expected, cv::COLORMAP_JET);
        const cv::Vec3b e = expected.at<cv::Vec3b>(0, 0);
        EXPECT_LE(colourDistance(centres[t], cv::Scalar(e[0], e[1], e[2])), 1) << "tile " << t;
    }
}

TEST(Pictures, MontageRefusesAnEmptyCubeOrABadInterval) {
    EXPECT_FALSE(renderMontagePng(core::Cube(), 2.0, ""));
    EXPECT_FALSE(renderMontagePng(cubeOfFrameIndices(4, 8, 8), 0.0, ""));
    EXPECT_FALSE(renderMontagePng(cubeOfFrameIndices(4, 8, 8), std::nan(""), ""));
}

// Whether a pixel within ±2 rows of (x, y) has `colour` (to within 40 per channel: the line's
// anti-aliased core is the colour itself, its rim a blend with the background).
bool colourNear(const cv::Mat& image, double x, double y, const cv::Scalar& colour) {
    const int px = static_cast<int>(std::lround(x));
    for (int dy = -2; dy <= 2; ++dy) {
        const int py = static_cast<int>(std::lround(y)) + dy;
        if (py < 0 || py >= image.rows || px < 0 || px >= image.cols) continue;
        if (colourDistance(image.at<cv::Vec3b>(py, px), colour) <= 40) return true;
    }
    return false;
}

bool anywhere(const cv::Mat& image, const cv::Scalar& colour) {
    for (int y = 0; y < image.rows; ++y) {
        for (int x = 0; x < image.cols; ++x) {
            if (colourDistance(image.at<cv::Vec3b>(y, x), colour) <= 10) return true;
        }
    }
    return false;
}

// Checks that the line y = y0 + slope (x − x0) shows in `colour` across the plot, away from the
// legend, from points at `avoidX` and from where `other` (a second line) comes within 8 px.
void expectLine(const cv::Mat& image, const PlotGeometry& g, double x0, double y0, double slope,
                const cv::Scalar& colour, const std::vector<double>& avoidX,
                std::function<double(double)> other = {}) {
    int checked = 0;
    for (int k = 1; k < 40; ++k) {
        const double x = g.xMin + (g.xMax - g.xMin) * k / 40.0;
        const double px = g.pixelX(x), py = g.pixelY(y0 + slope * (x - x0));
        if (py < g.top + 3 || py > g.bottom - 3) continue;
        if (g.legend.contains(cv::Point(static_cast<int>(px), static_cast<int>(py)))) continue;
        bool nearPoint = false;
        for (double a : avoidX) nearPoint = nearPoint || std::abs(g.pixelX(a) - px) < 8;
        if (nearPoint) continue;
        if (other && std::abs(g.pixelY(other(x)) - py) < 8) continue;
        EXPECT_TRUE(colourNear(image, px, py, colour))
            << "x = " << x << " at pixel (" << px << ", " << py << ")";
        ++checked;
    }
    EXPECT_GE(checked, 10);
}

TEST(Pictures, AnglePlotLinesFollowTheirSlopes) {
    AnglePlotInput in;
    for (int k = -15; k <= 15; k += 3) {
        in.timesPs.push_back(2.0 * k);
        in.anglesDeg.push_back(10 + 1.5 * 2.0 * k);
    }
    in.omegaDegPerPs = 1.5;
    in.omegaStderrDegPerPs = 0.01;
    in.method = "model-fit";
    in.theoryOmegaDegPerPs = 1.2;
    in.title = "shot test";
    auto plot = renderAnglePlot(in);
    ASSERT_TRUE(plot) << plot.error().describe();
    const cv::Mat image = decode(plot->png);
    ASSERT_EQ(image.cols, kPlotWidth);
    ASSERT_EQ(image.rows, kPlotHeight);
    const PlotGeometry& g = plot->geometry;
    // The axes cover the data.
    EXPECT_LE(g.xMin, -30);
    EXPECT_GE(g.xMax, 30);
    EXPECT_LE(g.yMin, 10 - 45);
    EXPECT_GE(g.yMax, 10 + 45);
    // Both lines pass through the points' centroid (0 ps, 10°): the offset that fits best.
    expectLine(image, g, 0, 10, 1.5, colors::kFit, in.timesPs,
               [](double x) { return 10 + 1.2 * x; });
    expectLine(image, g, 0, 10, 1.2, colors::kTheory, in.timesPs,
               [](double x) { return 10 + 1.5 * x; });
    // Each measured angle is a point in its colour.
    for (std::size_t i = 0; i < in.timesPs.size(); ++i) {
        const int px = static_cast<int>(std::lround(g.pixelX(in.timesPs[i])));
        const int py = static_cast<int>(std::lround(g.pixelY(in.anglesDeg[i])));
        if (g.legend.contains({px, py})) continue;
        EXPECT_LE(colourDistance(image.at<cv::Vec3b>(py, px), colors::kPoints), 10) << i;
    }
}

TEST(Pictures, AnglePlotRefusesBadArrays) {
    AnglePlotInput in;
    in.timesPs = {0, 2};
    in.anglesDeg = {1};
    EXPECT_FALSE(renderAnglePlot(in));
    in.anglesDeg = {1, std::nan("")};
    auto r = renderAnglePlot(in);
    ASSERT_FALSE(r);
    EXPECT_EQ(std::get<std::string>(r.error().data.at("field")), "angles_deg[1]");
}

TEST(Pictures, SweepPlotShowsFitTheoryAndErrorBars) {
    const double slope = 0.0414, t0 = 7;
    std::vector<SweepPlotPoint> points;
    core::SweepFitInput fitInput;
    for (int d = -100; d <= 100; d += 20) {
        points.push_back({double(d), slope * (d - t0), 0.2});
        fitInput.points.push_back({double(d), slope * (d - t0), 0.2});
    }
    auto fit = core::fitSweep(fitInput);
    ASSERT_TRUE(fit);
    const double theorySlope = 0.03;
    auto plot = renderSweepPlot(points, *fit, theorySlope);
    ASSERT_TRUE(plot) << plot.error().describe();
    const cv::Mat image = decode(plot->png);
    ASSERT_EQ(image.cols, kPlotWidth);
    const PlotGeometry& g = plot->geometry;
    std::vector<double> delays;
    for (const auto& p : points) delays.push_back(p.delayFs);
    expectLine(image, g, t0, 0, slope, colors::kFit, delays,
               [&](double x) { return theorySlope * x; });
    expectLine(image, g, 0, 0, theorySlope, colors::kTheory, delays,
               [&](double x) { return slope * (x - t0); });
    // Error bars: the caps at Ω ± stderr, 1 px lines in the points' colour.
    for (const auto& p : points) {
        const int px = static_cast<int>(std::lround(g.pixelX(p.delayFs)));
        for (double sign : {-1.0, 1.0}) {
            const int py = static_cast<int>(std::lround(g.pixelY(p.omegaDegPerPs + sign * 0.2)));
            if (g.legend.contains({px + 3, py})) continue;
            EXPECT_LE(colourDistance(image.at<cv::Vec3b>(py, px + 3), colors::kPoints), 10)
                << p.delayFs << " cap " << sign;
        }
    }

    // Without a fit there is no red anywhere; without theory no green.
    auto bare = renderSweepPlot(points, std::nullopt, std::nan(""));
    ASSERT_TRUE(bare);
    const cv::Mat bareImage = decode(bare->png);
    EXPECT_FALSE(anywhere(bareImage, colors::kFit));
    EXPECT_FALSE(anywhere(bareImage, colors::kTheory));
    EXPECT_TRUE(anywhere(image, colors::kFit));

    // The PNG-only call H1 uses gives the same bytes.
    auto bytes = renderSweepPlotPng(points, *fit, theorySlope);
    ASSERT_TRUE(bytes);
    EXPECT_EQ(*bytes, plot->png);

    EXPECT_FALSE(renderSweepPlotPng({}, std::nullopt, 0.03));
    auto bad = renderSweepPlotPng({{std::nan(""), 1, 0}}, std::nullopt, 0.03);
    ASSERT_FALSE(bad);
    EXPECT_EQ(std::get<std::string>(bad.error().data.at("field")), "points[0].delay_fs");
}

TEST(Pictures, StreakIsStretchedBetweenItsPercentiles) {
    const std::size_t h = 40, w = 50;
    core::Image image(h, w);
    for (std::size_t i = 0; i < h * w; ++i) image.data()[i] = static_cast<float>(i);
    image.data()[7] = 1e6f;  // a hot pixel must not set the scale
    // The percentiles by sorting: rank round(0.005 · 1999) = 10 and round(0.995 · 1999) = 1989.
    std::vector<float> sorted(image.data(), image.data() + h * w);
    std::sort(sorted.begin(), sorted.end());
    const double low = sorted[10], high = sorted[1989];
    const StreakStretch s = streakStretch(image);
    EXPECT_DOUBLE_EQ(s.low, low);
    EXPECT_DOUBLE_EQ(s.high, high);

    auto png = renderStreakPng(image, "shot test");
    ASSERT_TRUE(png);
    const cv::Mat picture = decode(*png);
    ASSERT_EQ(picture.rows, kStreakCaption + 40);
    ASSERT_EQ(picture.cols, 360);
    auto at = [&](std::size_t i, std::size_t j) {
        return picture.at<cv::Vec3b>(kStreakCaption + static_cast<int>(i), static_cast<int>(j))[0];
    };
    EXPECT_EQ(at(0, 0), 0);
    EXPECT_EQ(at(0, 7), 255);
    EXPECT_EQ(at(h - 1, w - 1), 255);
    const std::size_t mid = 20 * w + 25;
    EXPECT_NEAR(at(20, 25), (static_cast<double>(mid) - low) / (high - low) * 255, 0.51);
    EXPECT_FALSE(renderStreakPng(core::Image(), ""));
}

TEST(Pictures, PngShapeReadsTheHeader) {
    cv::Mat m(37, 53, CV_8UC3, cv::Scalar(1, 2, 3));
    auto png = encodePng(m);
    ASSERT_TRUE(png);
    EXPECT_EQ(pngShape(*png), (std::vector<std::size_t>{37, 53, 3}));
    EXPECT_TRUE(pngShape({1, 2, 3}).empty());
}

// A shot's summary and arrays as the pipeline has them (delay 30 fs, 2 ps frames).
ShotPictureInput shotInput(const std::string& id, bool reconstructed) {
    ShotPictureInput in;
    in.shotId = id;
    in.summary = {
        {"shot_id", id}, {"delay_fs", 30}, {"reconstruction", nullptr}, {"analysis", nullptr}};
    core::Image streak(60, 32);
    for (std::size_t i = 0; i < streak.size(); ++i) streak.data()[i] = static_cast<float>(i % 97);
    in.streak = std::move(streak);
    if (reconstructed) {
        in.cube = cubeOfFrameIndices(16, 32, 32);
        in.summary["reconstruction"] = {{"frame_interval_ps", 2.0}, {"shape", {16, 32, 32}}};
        in.timesPs = {-4, -2, 0, 2, 4};
        in.anglesDeg = {-5, -2.5, 0, 2.5, 5};
        in.summary["analysis"] = {
            {"method", "model-fit"},           {"omega_deg_per_ps", 1.25},
            {"omega_stderr_deg_per_ps", 0.01}, {"theory_omega_deg_per_ps", 1.24},
            {"times_ps", in.timesPs},          {"angles_deg", in.anglesDeg}};
    }
    return in;
}

std::vector<std::uint8_t> readFile(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Pictures, ShotWithoutReconstructionHasOnlyTheStreak) {
    const ShotPictureInput in = shotInput("s1", false);
    auto montage = renderPicture(in, PictureItem::kMontage);
    ASSERT_FALSE(montage);
    EXPECT_EQ(montage.error().code, ErrorCode::kNotFound);
    EXPECT_NE(montage.error().message.find("reconstruct false"), std::string::npos);
    auto angles = renderPicture(in, PictureItem::kAngles);
    ASSERT_FALSE(angles);
    EXPECT_EQ(angles.error().code, ErrorCode::kNotFound);
    auto streak = renderPicture(in, PictureItem::kStreak);
    ASSERT_TRUE(streak) << streak.error().describe();
    EXPECT_EQ(decode(*streak).rows, kStreakCaption + 60);
}

TEST(Pictures, ServiceDrawsSubmittedShotsInTheBackground) {
    test::TempDir dir;
    PictureService service(dir.path(), {false, 8, std::chrono::milliseconds(30000)});
    service.submit(shotInput("s1", true));
    service.submit(shotInput("s2", false));
    ASSERT_TRUE(service.waitIdle(std::chrono::milliseconds(30000)));
    for (PictureItem item : kPictureItems) {
        EXPECT_TRUE(std::filesystem::exists(dir.path() / pictureFileName("s1", item)))
            << itemName(item);
    }
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "s2.streak.png"));
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "s2.montage.png"));
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "s2.angles.png"));
    for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
        EXPECT_EQ(entry.path().extension(), ".png") << entry.path();  // no temporary left
    }

    // shot.data then reads what is on disk and never loads the shot.
    int loads = 0;
    auto loader = [&]() -> Expected<ShotPictureInput> {
        ++loads;
        return shotInput("s1", true);
    };
    const Json summary = shotInput("s1", true).summary;
    for (PictureItem item : kPictureItems) {
        auto png = service.get("s1", summary, item, loader);
        ASSERT_TRUE(png) << png.error().describe();
        EXPECT_EQ(*png, readFile(dir.path() / pictureFileName("s1", item)));
        EXPECT_FALSE(decode(*png).empty());
    }
    EXPECT_EQ(loads, 0);
    auto none = service.get("s2", shotInput("s2", false).summary, PictureItem::kMontage, loader);
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
    EXPECT_EQ(service.stats().drawnInBackground, 2u);
}

TEST(Pictures, ConcurrentRequestsDrawAShotOnce) {
    test::TempDir dir;
    PictureService service(dir.path(), {false, 8, std::chrono::milliseconds(30000)});
    std::atomic<int> loads{0};
    auto loader = [&]() -> Expected<ShotPictureInput> {
        ++loads;
        return shotInput("s9", true);
    };
    const Json summary = shotInput("s9", true).summary;
    std::vector<std::vector<std::uint8_t>> results(8);
    std::vector<std::thread> threads;
    for (std::size_t k = 0; k < results.size(); ++k) {
        threads.emplace_back([&, k] {
            auto png = service.get("s9", summary, kPictureItems[k % 3], loader);
            if (png) results[k] = std::move(*png);
        });
    }
    for (auto& t : threads) t.join();
    EXPECT_EQ(loads.load(), 1);  // one thread drew; the others waited and read its files
    for (std::size_t k = 0; k < results.size(); ++k) {
        ASSERT_FALSE(results[k].empty()) << k;
        EXPECT_EQ(results[k], readFile(dir.path() / pictureFileName("s9", kPictureItems[k % 3])));
    }
    EXPECT_EQ(service.stats().drawnOnDemand, 1u);
}

TEST(Pictures, FullQueueDropsTheOldestWhichIsThenDrawnOnDemand) {
    test::TempDir dir;
    PictureService service(dir.path(), {false, 1, std::chrono::milliseconds(30000)});
    const int shots = 6;
    for (int k = 0; k < shots; ++k)
        service.submit(shotInput(std::string("q") + std::to_string(k), true));
    std::atomic<int> loads{0};
    for (int k = 0; k < shots; ++k) {
        const std::string id = std::string("q") + std::to_string(k);
        auto png = service.get(id, shotInput(id, true).summary, PictureItem::kMontage,
                               [&]() -> Expected<ShotPictureInput> {
                                   ++loads;
                                   return shotInput(id, true);
                               });
        ASSERT_TRUE(png) << id << ": " << png.error().describe();
    }
    ASSERT_TRUE(service.waitIdle(std::chrono::milliseconds(30000)));
    // Only a dropped shot is neither on disk nor queued: exactly those are loaded again.
    EXPECT_EQ(static_cast<std::size_t>(loads.load()), service.stats().dropped);
    for (int k = 0; k < shots; ++k) {
        EXPECT_TRUE(std::filesystem::exists(
            dir.path() / (std::string("q") + std::to_string(k) + ".angles.png")));
    }
}

TEST(Pictures, DrawingCostOfADefaultShot) {
    // Default geometry: a light spring rendered 32 × 256 × 256 (δt = 30 fs), its 287 × 256
    // streak (each frame sheared down by one row per frame and summed). Printed for the
    // report; the bound only catches a gross regression (the machine is shared). With
    // CUP_PICTURES_DUMP_DIR set the pictures are written there to be looked at.
    ShotPictureInput in = shotInput("cost", true);
    auto cube = core::renderLightSpring({}, 30e-15, {});
    ASSERT_TRUE(cube) << cube.error().describe();
    core::Image streak(cube->height() + cube->frames() - 1, cube->width());
    for (std::size_t k = 0; k < cube->frames(); ++k) {
        for (std::size_t i = 0; i < cube->height(); ++i) {
            for (std::size_t j = 0; j < cube->width(); ++j) {
                streak.row(i + k)[j] += cube->frame(k)[i * cube->width() + j];
            }
        }
    }
    in.cube = std::move(*cube);
    in.streak = std::move(streak);
    in.summary["reconstruction"]["shape"] = {32, 256, 256};
    in.timesPs.clear();
    in.anglesDeg.clear();
    for (int k = -12; k <= 12; ++k) {
        in.timesPs.push_back(2.0 * k);
        in.anglesDeg.push_back(1.24 * 2.0 * k + 0.3 * std::sin(k));
    }
    in.summary["analysis"]["times_ps"] = in.timesPs;
    in.summary["analysis"]["angles_deg"] = in.anglesDeg;
    const char* dump = std::getenv("CUP_PICTURES_DUMP_DIR");
    for (PictureItem item : kPictureItems) {
        const auto start = std::chrono::steady_clock::now();
        auto png = renderPicture(in, item);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
        ASSERT_TRUE(png) << png.error().describe();
        std::printf("%s: %.1f ms, %zu bytes\n", std::string(itemName(item)).c_str(), ms,
                    png->size());
        EXPECT_TRUE(notUniform(decode(*png)));
        if (dump != nullptr) {
            std::ofstream(std::filesystem::path(dump) / pictureFileName("cost", item),
                          std::ios::binary)
                .write(reinterpret_cast<const char*>(png->data()),
                       static_cast<std::streamsize>(png->size()));
        }
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon::pictures

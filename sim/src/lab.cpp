// SimLab: starting the devices around one World and the calls that change the world directly.

#include <cup/sim/lab.h>

#include <algorithm>
#include <cmath>

#include <spdlog/spdlog.h>

#include <cup/core/units.h>
#include <cup/sim/protocol/delay_optics.h>
#include <cup/sim/protocol/remoteex_manual.h>

#include "lab_impl.h"
#include "lab_ports.h"

namespace cup::sim {

namespace {

constexpr const char* kCameraSerial = "CUPSIM01";

Expected<drivers::MaskOrigin> maskOriginFor(const SimLabConfig& config,
                                            const dlpc900::MirrorArray& dmd) {
    const WorldGeometry& g = config.world.geometry;
    if (g.height > dmd.height || g.width > dmd.width) {
        return Error::invalidParams("world.height/width",
                                    "a mask no larger than the DMD's " +
                                        std::to_string(dmd.height) + "×" +
                                        std::to_string(dmd.width) + " mirrors",
                                    std::to_string(g.height) + "×" + std::to_string(g.width));
    }
    // Centred, rounding up-left: rows 412..667 and columns 832..1087 for 256 × 256.
    const drivers::MaskOrigin origin = config.maskOrigin.value_or(
        drivers::MaskOrigin{(dmd.height - g.height) / 2, (dmd.width - g.width) / 2});
    if (origin.row + g.height > dmd.height || origin.column + g.width > dmd.width) {
        return Error::invalidParams(
            "dmd.mask_origin", "an origin that keeps the mask on the mirror array",
            "[" + std::to_string(origin.row) + ", " + std::to_string(origin.column) + "]");
    }
    return origin;
}

// The streak unit offers its usual ranges and, if the world's own default is not among them,
// that one too: a unit that cannot reproduce the world's sweep would make a useless lab.
StreakUnitServerConfig streakConfigFor(const SimLabConfig& config, const WorldConfig& world) {
    StreakUnitServerConfig s;
    s.host = config.streakHost;
    s.port = config.streakPort;
    s.dataPort = config.streakDataPort;
    s.initial = defaultStreakSettings(world);
    bool listed = false;
    for (const std::string& spelling : s.timeRanges) {
        const auto seconds = remoteex::secondsOfTimeRange(spelling);
        listed =
            listed || (seconds && std::fabs(*seconds - s.initial.timeRange) <= 1e-6 * *seconds);
    }
    if (!listed) {
        s.timeRanges.insert(s.timeRanges.begin(),
                            remoteex::spellTimeRange(s.initial.timeRange));
    }
    return s;
}

}  // namespace

Expected<std::unique_ptr<SimLab>> SimLab::start(SimLabConfig config) {
    auto world = World::create(config.world);
    if (!world) return fail(std::move(world).error());
    Dlpc900EmulatorConfig dmdConfig;
    dmdConfig.pixelByteOrder = config.dmdPixelByteOrder.value_or(dlpc900::kDefaultPixelByteOrder);
    auto emulator = std::make_unique<Dlpc900Emulator>(dmdConfig);
    auto origin = maskOriginFor(config, emulator->config().geometry);
    if (!origin) return fail(std::move(origin).error());
    auto impl = std::make_unique<Impl>(config, std::move(*world), *origin);
    impl->dmd = std::move(emulator);
    // Every mirror starts off, as on a DMD that shows nothing yet.
    const WorldGeometry& g = config.world.geometry;
    CUP_TRY(impl->world.setMask(core::Image(g.height, g.width)));
    impl->shownWindow = drivers::BitPattern(g.height, g.width);

    // The camera's fixed port first: it is the one a second lab on this machine would hit.
    CUP_TRY(checkGvcpPortFree(config.cameraAddress));

    auto dmdServer = DmdHidTcpServer::start(*impl->dmd, {config.dmdHost, config.dmdPort});
    if (!dmdServer) return fail(std::move(dmdServer).error());
    impl->dmdServer = std::move(*dmdServer);
    impl->config.dmdPort = impl->dmdServer->port();

    StageSimulatorConfig stageConfig;
    stageConfig.address = config.stageHost;
    stageConfig.port = config.stagePort;
    if (config.stageMap) stageConfig.map = *config.stageMap;
    if (config.stageWordOrder) stageConfig.wordOrder = *config.stageWordOrder;
    if (config.stageNmPerCount) stageConfig.nmPerCount = *config.stageNmPerCount;
    stageConfig.seed = config.world.seed;
    auto stage = StageSimulator::start(stageConfig);
    if (!stage) return fail(std::move(stage).error());
    impl->stage = std::move(*stage);
    impl->config.stagePort = impl->stage->port();

    auto streak = StreakUnitServer::start(streakConfigFor(config, impl->world.config()));
    if (!streak) return fail(std::move(streak).error());
    impl->streak = std::move(*streak);
    impl->config.streakPort = impl->streak->port();
    impl->config.streakDataPort = impl->streak->dataPort();

    FakeCameraConfig cameraConfig;
    cameraConfig.address = config.cameraAddress;
    cameraConfig.serial = kCameraSerial;
    cameraConfig.triggerFrequency = config.cameraTriggerFrequency;
    Impl* raw = impl.get();
    auto camera = FakeCamera::start(
        cameraConfig, [raw](const RenderRequest& request) { return raw->renderFrame(request); });
    if (!camera) return fail(std::move(camera).error());
    impl->camera = std::move(*camera);
    return std::unique_ptr<SimLab>(new SimLab(std::move(impl)));
}

SimLab::SimLab(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

SimLab::~SimLab() = default;

const std::string& SimLab::cameraAddress() const { return impl_->config.cameraAddress; }
int SimLab::stagePort() const { return impl_->config.stagePort; }
std::uint16_t SimLab::streakPort() const { return impl_->config.streakPort; }
std::uint16_t SimLab::streakDataPort() const { return impl_->config.streakDataPort; }
std::uint16_t SimLab::dmdPort() const { return impl_->config.dmdPort; }

std::size_t SimLab::sensorHeight() const {
    std::lock_guard lock(impl_->worldMutex);
    return impl_->world.sensorHeight();
}

std::size_t SimLab::sensorWidth() const {
    std::lock_guard lock(impl_->worldMutex);
    return impl_->world.sensorWidth();
}

core::Image SimLab::nominalMask() const {
    std::lock_guard lock(impl_->worldMutex);
    impl_->syncWorldLocked();
    return impl_->world.nominalMask();
}

Status SimLab::setIllumination(const Illumination& illumination) {
    std::lock_guard lock(impl_->worldMutex);
    return impl_->world.setIllumination(illumination);
}

Status SimLab::configureSource(const SourceConfig& source) {
    std::lock_guard lock(impl_->worldMutex);
    WorldConfig wanted = impl_->config.world;
    wanted.source = source;
    auto rebuilt = World::create(wanted);
    if (!rebuilt) return fail(std::move(rebuilt).error());
    World& old = impl_->world;
    CUP_TRY(rebuilt->setMask(old.nominalMask()));
    CUP_TRY(rebuilt->setStreak(old.streak()));
    CUP_TRY(rebuilt->setCommandedDelay(old.commandedDelay()));
    CUP_TRY(rebuilt->setIllumination(old.illumination()));
    rebuilt->setNextShotIndex(old.nextShotIndex());
    impl_->world = std::move(*rebuilt);
    impl_->config.world = wanted;
    return ok();
}

WorldConfig SimLab::worldConfig() const {
    std::lock_guard lock(impl_->worldMutex);
    return impl_->config.world;
}

std::optional<ShotTruth> SimLab::lastShotTruth() const {
    std::lock_guard lock(impl_->worldMutex);
    const auto& shot = impl_->world.lastShot();
    if (!shot) return std::nullopt;
    return shot->truth;
}

void SimLab::Impl::syncWorldLocked() {
    const WorldGeometry& g = world.config().geometry;
    drivers::BitPattern window(g.height, g.width);  // all off while nothing is displayed
    const auto shown = dmd->displayedPattern();
    if (shown && origin.row + g.height <= shown->height &&
        origin.column + g.width <= shown->width) {
        for (std::size_t i = 0; i < g.height; ++i) {
            const std::uint8_t* row = shown->bits.data() + (origin.row + i) * shown->width;
            std::copy_n(row + origin.column, g.width, window.bits.data() + i * g.width);
        }
    }
    if (!shownWindow || *shownWindow != window) {
        if (auto set = world.setMask(drivers::toImage(window)); set) {
            shownWindow = std::move(window);
        } else {
            spdlog::warn("simulated lab: the DMD's mask cannot be imaged: {}", set.error().message);
        }
    }

    const double delayFs =
        optics::delayFsAtCarriage(stage->positionUm(), config.stageZeroPositionUm);
    if (auto set = world.setCommandedDelay(units::fsToSeconds(delayFs)); !set) {
        // Out of the world's ±1 ns: the light keeps the last delay it could have.
        if (!delayWarned) spdlog::warn("simulated lab: {}", set.error().message);
        delayWarned = true;
    } else {
        delayWarned = false;
    }

    if (auto set = world.setStreak(streak->settings()); !set) {
        spdlog::warn("simulated lab: streak settings not taken: {}", set.error().message);
    }
}

}  // namespace cup::sim

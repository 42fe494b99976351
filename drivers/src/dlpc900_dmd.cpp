// The DLPC900 backend of the DMD driver (dmd_dlpc900.h): pattern-on-the-fly uploads.

#include <cup/drivers/dmd_dlpc900.h>

#include <spdlog/spdlog.h>

#include <cup/drivers/dmd_erle.h>
#include <cup/drivers/dmd_image.h>
#include <cup/drivers/dmd_protocol.h>

namespace cup::drivers {
namespace {

using dlpc900::Command;

constexpr std::uint8_t kStatusParked = 0x01;
constexpr std::uint8_t kStatusSequencerRunning = 0x02;
constexpr std::uint16_t kImageIndex = 0;  // one 24-bit image holds the mask at bit 0

std::vector<std::uint8_t> littleEndian(std::uint32_t value, int bytes) {
    std::vector<std::uint8_t> out;
    for (int k = 0; k < bytes; ++k) out.push_back(static_cast<std::uint8_t>(value >> (8 * k)));
    return out;
}

class Dlpc900Dmd final : public Dmd {
public:
    Dlpc900Dmd(Dlpc900DmdConfig config, std::unique_ptr<HidTransport> transport)
        : Dmd(DeviceIdentity{config.name, "dmd", "dlpc900",
                             transport->kind() + " " + transport->address()},
              config.timeout, config.settings),
          pixelByteOrder_(config.pixelByteOrder),
          transport_(std::move(transport)),
          link_(*transport_) {}

    ~Dlpc900Dmd() override { transport_->close(); }

protected:
    Status doConnect(Deadline deadline) override {
        maskShown_ = false;
        if (auto opened = transport_->open(deadline); !opened) {
            return fail(named("connect", std::move(opened).error()));
        }
        auto firmware = link_.readFirmware(deadline);
        if (!firmware) {
            transport_->close();
            return fail(named("connect", std::move(firmware).error()));
        }
        if (firmware->dmdType != dlpc900::kDmdTypeDlp6500) {
            transport_->close();
            return fail(unavailable("is a DLPC900 driving DMD type " +
                                    std::to_string(firmware->dmdType) +
                                    ", not a DLP6500 (type 1); cupd's DMD driver drives only a "
                                    "DLP6500"));
        }
        firmware_ = firmware->applicationVersion + " (" + firmware->tag + ")";
        spdlog::info("{}: DLPC900 firmware {}, API {}, DLP6500", identity().name,
                     firmware->applicationVersion, firmware->apiVersion);
        return ok();
    }

    void doDisconnect() override {
        maskShown_ = false;
        transport_->close();
    }

    Expected<DmdUploadReport> doUpload(const BitPattern& frame, Deadline deadline,
                                       const DmdProgressCallback& progress) override {
        const auto start = Clock::now();
        const auto reportsBefore = link_.counters().reportsWritten;
        maskShown_ = false;
        const BitPattern planes[] = {frame};
        auto packed = dlpc900::packBitPlanes(planes);
        if (!packed) return fail(std::move(packed).error());
        auto image = dlpc900::encodeImage(*packed, pixelByteOrder_);
        if (!image) return fail(std::move(image).error());

        // An error latched by an earlier command would be blamed on this upload's BMP loads.
        if (auto cleared = link_.read(Command::kErrorCode, deadline); !cleared) {
            return fail(named("load mask", std::move(cleared).error()));
        }
        if (auto done = configureSequence(static_cast<std::uint32_t>(image->size()), deadline);
            !done) {
            return fail(named("load mask", std::move(done).error()));
        }
        DmdUploadReport report;
        report.imageBytes = image->size();
        if (auto sent = sendImage(*image, start, deadline, progress, report); !sent) {
            return fail(named("load mask", std::move(sent).error()));
        }
        if (auto started = startSequence(deadline); !started) {
            return fail(named("load mask", std::move(started).error()));
        }
        maskShown_ = true;
        report.seconds = std::chrono::duration<double>(Clock::now() - start).count();
        report.reportsWritten =
            static_cast<std::size_t>(link_.counters().reportsWritten - reportsBefore);
        return report;
    }

    Expected<DmdStatus> doStatus(Deadline deadline) override {
        auto status = link_.read(Command::kMainStatus, deadline);
        if (!status) return fail(named("status", std::move(status).error()));
        if (status->empty()) return fail(fault("status", "the main status reply is empty"));
        DmdStatus out;
        out.parked = ((*status)[0] & kStatusParked) != 0;
        out.sequencerRunning = ((*status)[0] & kStatusSequencerRunning) != 0;
        out.displaying = out.sequencerRunning && maskShown_;
        out.staleReportsDiscarded = link_.counters().staleReportsDiscarded;
        out.firmware = firmware_;
        return out;
    }

private:
    // The controller refuses mode and LUT changes while the sequencer runs, and wants the
    // images again after any LUT change: stop, mode, LUT, then announce the image.
    Status configureSequence(std::uint32_t imageBytes, Deadline deadline) {
        const std::uint8_t stop[] = {static_cast<std::uint8_t>(dlpc900::Sequencer::kStop)};
        CUP_TRY(link_.write(Command::kPatternStartStop, stop, deadline));
        const std::uint8_t mode[] = {static_cast<std::uint8_t>(dlpc900::DisplayMode::kOnTheFly)};
        CUP_TRY(link_.write(Command::kDisplayMode, mode, deadline));
        dlpc900::LutEntry entry;
        entry.exposureUs = settings().exposureUs;
        entry.imageIndex = kImageIndex;
        entry.bitPosition = 0;
        CUP_TRY(link_.write(Command::kLutDefinition, dlpc900::encodeLutEntry(entry), deadline));
        auto lut = littleEndian(1, 2);  // one entry…
        const auto forever = littleEndian(0, 4);  // …shown until stopped
        lut.insert(lut.end(), forever.begin(), forever.end());
        CUP_TRY(link_.write(Command::kLutConfiguration, lut, deadline));
        auto init = littleEndian(kImageIndex, 2);
        const auto size = littleEndian(imageBytes, 4);
        init.insert(init.end(), size.begin(), size.end());
        CUP_TRY(link_.write(Command::kInitBmpLoad, init, deadline));
        return ok();
    }

    // BMP loads never ask for a reply (the controller would answer each with the buffer it is
    // filling); the latched error code afterwards says whether every one was taken.
    Status sendImage(const std::vector<std::uint8_t>& image, Clock::time_point start,
                     Deadline deadline, const DmdProgressCallback& progress,
                     DmdUploadReport& report) {
        std::vector<std::uint8_t> packet;
        packet.reserve(2 + dlpc900::kMaxBmpChunkBytes);
        int lastPercent = -1;
        for (std::size_t offset = 0; offset < image.size();) {
            if (Clock::now() >= deadline) {
                return Error{cup::ErrorCode::kTimeout,
                             "the upload ran out of time after " + std::to_string(offset) +
                                 " of " + std::to_string(image.size()) + " bytes",
                             {{"timeout_ms",
                               static_cast<std::int64_t>(
                                   std::chrono::duration_cast<Milliseconds>(Clock::now() - start)
                                       .count())}}};
            }
            const std::size_t n = std::min(dlpc900::kMaxBmpChunkBytes, image.size() - offset);
            packet = littleEndian(static_cast<std::uint32_t>(n), 2);
            packet.insert(packet.end(), image.begin() + static_cast<std::ptrdiff_t>(offset),
                          image.begin() + static_cast<std::ptrdiff_t>(offset + n));
            CUP_TRY(link_.send(Command::kBmpLoad, packet, deadline));
            offset += n;
            ++report.bmpCommands;
            const int percent = static_cast<int>(offset * 100 / image.size());
            if (progress && percent != lastPercent) {
                lastPercent = percent;
                progress(DmdUploadProgress{offset, image.size(), Clock::now() - start});
            }
        }
        return link_.checkNoLatchedError(Command::kBmpLoad, deadline);
    }

    Status startSequence(Deadline deadline) {
        const std::uint8_t start[] = {static_cast<std::uint8_t>(dlpc900::Sequencer::kStart)};
        CUP_TRY(link_.write(Command::kPatternStartStop, start, deadline));
        auto status = link_.read(Command::kMainStatus, deadline);
        if (!status) return fail(std::move(status).error());
        if (status->empty() || ((*status)[0] & kStatusSequencerRunning) == 0) {
            return Error{cup::ErrorCode::kDeviceFault,
                         "the sequencer did not start after the upload (main status " +
                             std::to_string(status->empty() ? 0 : (*status)[0]) + ")",
                         {}};
        }
        return ok();
    }

    // The link's errors, named for this device and operation the way every driver names them.
    Error named(const char* operation, Error error) const {
        Error out = error;
        switch (error.code) {
            case cup::ErrorCode::kTimeout: {
                std::int64_t waited = 0;
                if (auto it = error.data.find("timeout_ms"); it != error.data.end()) {
                    if (const auto* ms = std::get_if<std::int64_t>(&it->second)) waited = *ms;
                }
                out = timeout(operation, Milliseconds{waited});
                out.message += " (" + error.message + ")";
                break;
            }
            case cup::ErrorCode::kDeviceFault: out = fault(operation, error.message); break;
            case cup::ErrorCode::kDeviceUnavailable: out = unavailable(error.message); break;
            default: return error;
        }
        for (auto& [key, value] : error.data) out.data.try_emplace(key, value);
        return out;
    }

    const dlpc900::PixelByteOrder pixelByteOrder_;
    std::unique_ptr<HidTransport> transport_;
    dlpc900::Link link_;
    std::string firmware_;
    bool maskShown_ = false;  // touched only under the device lock
};

}  // namespace

std::unique_ptr<Dmd> makeDlpc900Dmd(Dlpc900DmdConfig config,
                                    std::unique_ptr<HidTransport> transport) {
    return std::make_unique<Dlpc900Dmd>(std::move(config), std::move(transport));
}

}  // namespace cup::drivers

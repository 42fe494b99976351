#include "aravis_stream_pump.h"

#include <pthread.h>

#include <cstring>

#include <spdlog/spdlog.h>

namespace cup::drivers::aravis {

namespace {

constexpr guint64 kPopTimeoutUs = 5000;  // how long stop() (each shot's disarm) may wait for the thread

std::optional<CameraFrame> copyImage(ArvBuffer* buffer) {
    if (arv_buffer_get_status(buffer) != ARV_BUFFER_STATUS_SUCCESS) return std::nullopt;
    const auto payloadType = arv_buffer_get_payload_type(buffer);
    if (payloadType != ARV_BUFFER_PAYLOAD_TYPE_IMAGE &&
        payloadType != ARV_BUFFER_PAYLOAD_TYPE_EXTENDED_CHUNK_DATA) {
        return std::nullopt;
    }
    const int width = arv_buffer_get_image_width(buffer);
    const int height = arv_buffer_get_image_height(buffer);
    const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
    if (width <= 0 || height <= 0) return std::nullopt;
    std::size_t size = 0;
    const auto* data = static_cast<const std::uint8_t*>(arv_buffer_get_image_data(buffer, &size));
    const auto pixelCount = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);

    CameraFrame frame;
    frame.image.width = static_cast<std::size_t>(width);
    frame.image.height = static_cast<std::size_t>(height);
    frame.image.pixels.resize(pixelCount);
    frame.frameId = arv_buffer_get_frame_id(buffer);
    if (format == ARV_PIXEL_FORMAT_MONO_16) {
        if (data == nullptr || size < 2 * pixelCount) return std::nullopt;
        // GigE Vision's Mono16 is little-endian, as is every host cupd runs on.
        std::memcpy(frame.image.pixels.data(), data, 2 * pixelCount);
        frame.pixelFormat = PixelFormat::kMono16;
    } else if (format == ARV_PIXEL_FORMAT_MONO_8) {
        if (data == nullptr || size < pixelCount) return std::nullopt;
        for (std::size_t i = 0; i < pixelCount; ++i) frame.image.pixels[i] = data[i];
        frame.pixelFormat = PixelFormat::kMono8;
    } else {
        return std::nullopt;  // configure() only ever sets Mono8 or Mono16
    }
    return frame;
}

}  // namespace

StreamPump::StreamPump(ArvStream* stream, CameraFrameQueue& queue, StreamStatsBoard& stats)
    : stream_(ARV_STREAM(g_object_ref(stream))), queue_(queue), stats_(stats) {
    thread_ = std::thread([this] { loop(); });
}

StreamPump::~StreamPump() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    refreshCounters();
    stats_.retireLive();
}

void StreamPump::loop() {
    pthread_setname_np(pthread_self(), "cup-cam-pump");
    try {
        while (!stop_.load()) {
            if (ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream_.get(), kPopTimeoutUs)) {
                handOver(buffer);
            }
            refreshCounters();
        }
    } catch (const std::exception& e) {
        spdlog::error("camera stream pump stopped: {}", e.what());
    } catch (...) {
        spdlog::error("camera stream pump stopped on an unknown exception");
    }
}

void StreamPump::handOver(ArvBuffer* buffer) {
    std::optional<CameraFrame> frame = copyImage(buffer);
    arv_stream_push_buffer(stream_.get(), buffer);  // back into the pool before anything else
    if (!frame) return;
    frame->receivedAt = Clock::now();
    ++delivered_;
    refreshCounters();  // whoever gets this frame sees it counted
    queue_.push(std::move(*frame));
}

void StreamPump::refreshCounters() {
    guint64 completed = 0;
    guint64 failures = 0;
    guint64 underruns = 0;
    arv_stream_get_statistics(stream_.get(), &completed, &failures, &underruns);
    PumpCounters now;
    now.completed = completed;
    now.failures = failures;
    now.underruns = underruns;
    now.missingPackets = arv_stream_get_info_uint64_by_name(stream_.get(), "n_missing_packets");
    now.resentPackets = arv_stream_get_info_uint64_by_name(stream_.get(), "n_resent_packets");
    now.delivered = delivered_;
    stats_.publishLive(now);
}

}  // namespace cup::drivers::aravis

// The `devices` block: the camera, streak-unit and DMD readers, and the block as a whole.

#include <cup/drivers/device_config.h>

#include <arpa/inet.h>

#include <cmath>

#include "device_config_parts.h"

namespace cup::drivers {

namespace {

using Json = nlohmann::json;

constexpr std::int64_t kMaxTimeoutMs = 3'600'000;
constexpr double kMaxExposureUs = 3.6e9;

Status readTimeout(const ConfigFields& f, const char* key, Milliseconds& timeout) {
    std::int64_t ms = timeout.count();
    CUP_TRY(f.read(key, ms, 1, kMaxTimeoutMs));
    timeout = Milliseconds{ms};
    return ok();
}

Status requirePresent(const ConfigFields& f, std::string_view key, const std::string& expected) {
    if (f.has(key)) return ok();
    return Error::invalidParams(f.field(key), expected, std::string("missing"),
                                "config " + f.field(key) + " is missing: " + expected);
}

bool isIpv4(const std::string& text) {
    in_addr ignored{};
    return ::inet_pton(AF_INET, text.c_str(), &ignored) == 1;
}

Status requireIpv4(const ConfigFields& f, std::string_view key, const std::string& value) {
    if (isIpv4(value)) return ok();
    return Error::invalidParams(f.field(key), "an IPv4 address such as 192.168.10.2", value);
}

Status readCameraSettings(const ConfigFields& f, CameraSettings& s) {
    CUP_TRY(f.read("width", s.width, 1, 65535));
    CUP_TRY(f.read("height", s.height, 1, 65535));
    CUP_TRY(f.read("offset_x", s.offsetX, 0, 65535));
    CUP_TRY(f.read("offset_y", s.offsetY, 0, 65535));
    CUP_TRY(f.read("binning_horizontal", s.binningHorizontal, 1, 64));
    CUP_TRY(f.read("binning_vertical", s.binningVertical, 1, 64));
    std::string format = toString(s.pixelFormat);
    CUP_TRY(f.readChoice("pixel_format", format, {"Mono8", "Mono16"}));
    s.pixelFormat = format == "Mono8" ? PixelFormat::kMono8 : PixelFormat::kMono16;
    double exposureUs = s.exposure * 1e6;
    CUP_TRY(f.read("exposure_us", exposureUs, 1, kMaxExposureUs));
    s.exposure = exposureUs * 1e-6;
    std::string trigger = toString(s.trigger);
    CUP_TRY(f.readChoice("trigger", trigger, {"software", "external"}));
    s.trigger = trigger == "external" ? TriggerSource::kExternal : TriggerSource::kSoftware;
    if (f.has("streak_time_range_ps")) {
        double ps = 0;
        CUP_TRY(f.read("streak_time_range_ps", ps, 1e-3, 1e12));
        s.streakTimeRange = ps * 1e-12;
    }
    CUP_TRY(f.read("mcp_gain", s.mcpGain, 0, 65535));
    if (f.has("streak_mode")) {
        std::string mode;
        CUP_TRY(f.readChoice("streak_mode", mode, {"Focus", "Operate"}));
        s.streakMode = streakModeFromString(mode);
    }
    return ok();
}

}  // namespace

Status requireBackend(const ConfigFields& block, std::string_view backend) {
    // Built by append: g++ 12 misreads `"\"" + std::string(...)` as an overlapping memcpy.
    std::string quoted;
    quoted.append("\"").append(backend).append("\"");
    CUP_TRY(requirePresent(block, "backend", "\"backend\": " + quoted));
    std::string chosen;
    CUP_TRY(block.read("backend", chosen));
    if (chosen == backend) return ok();
    std::string message = "config " + block.field("backend") + ": no backend '";
    message.append(chosen).append("' for this device (known: ").append(backend).append(")");
    return Error::invalidParams(block.field("backend"), quoted, chosen, message);
}

Expected<AravisCameraConfig> parseCameraBlock(const Json& block, const std::string& where) {
    auto opened = ConfigFields::open(block, where,
                                     {"backend",
                                      "address",
                                      "interface_address",
                                      "packet_size",
                                      "packet_resend",
                                      "packet_socket",
                                      "socket_buffer_bytes",
                                      "buffer_count",
                                      "queue_capacity",
                                      "timeout_ms",
                                      "width",
                                      "height",
                                      "offset_x",
                                      "offset_y",
                                      "binning_horizontal",
                                      "binning_vertical",
                                      "pixel_format",
                                      "exposure_us",
                                      "trigger",
                                      "streak_time_range_ps",
                                      "mcp_gain",
                                      "streak_mode"});
    if (!opened) return fail(std::move(opened).error());
    const ConfigFields& f = *opened;
    CUP_TRY(requireBackend(f, "aravis"));
    AravisCameraConfig c;
    CUP_TRY(requirePresent(f, "address", "the camera's IPv4 address"));
    CUP_TRY(f.read("address", c.address));
    CUP_TRY(requireIpv4(f, "address", c.address));
    CUP_TRY(f.read("interface_address", c.interfaceAddress));
    if (!c.interfaceAddress.empty())
        CUP_TRY(requireIpv4(f, "interface_address", c.interfaceAddress));
    CUP_TRY(f.read("packet_size", c.packetSize, 576, 16384));
    CUP_TRY(f.read("packet_resend", c.packetResend));
    CUP_TRY(f.read("packet_socket", c.packetSocket));
    CUP_TRY(f.read("socket_buffer_bytes", c.socketBufferBytes, 65536, 1 << 30));
    CUP_TRY(f.read("buffer_count", c.bufferCount, 2, 256));
    CUP_TRY(f.read("queue_capacity", c.queueCapacity, 1, 256));
    CUP_TRY(readTimeout(f, "timeout_ms", c.defaultTimeout));
    CUP_TRY(readCameraSettings(f, c.initial));
    return c;
}

Expected<RemoteExConfig> parseStreakBlock(const Json& block, const std::string& where) {
    auto opened =
        ConfigFields::open(block, where,
                           {"backend", "host", "port", "data_port", "location", "start_application",
                            "timeout_ms", "time_range_ps", "mcp_gain", "mode", "shutter"});
    if (!opened) return fail(std::move(opened).error());
    const ConfigFields& f = *opened;
    CUP_TRY(requireBackend(f, "remoteex"));
    RemoteExConfig c;
    CUP_TRY(requirePresent(f, "host", "the IPv4 address of the HPD-TA computer"));
    CUP_TRY(f.read("host", c.host));
    CUP_TRY(requireIpv4(f, "host", c.host));
    CUP_TRY(f.read("port", c.port, 1, 65535));
    CUP_TRY(f.read("data_port", c.dataPort, 0, 65535));
    CUP_TRY(f.read("location", c.location));
    CUP_TRY(f.read("start_application", c.startApplication));
    CUP_TRY(readTimeout(f, "timeout_ms", c.defaultTimeout));
    StreakUnitSettings& s = c.initial;
    double ps = s.timeRange * 1e12;
    CUP_TRY(f.read("time_range_ps", ps, 1e-3, 1e12));
    s.timeRange = ps * 1e-12;
    CUP_TRY(f.read("mcp_gain", s.mcpGain, 0, 65535));
    std::string mode = toString(s.mode);
    CUP_TRY(f.readChoice("mode", mode, {"Focus", "Operate"}));
    s.mode = streakModeFromString(mode).value_or(StreakMode::kFocus);
    std::string shutter = toString(s.shutter);
    CUP_TRY(f.readChoice("shutter", shutter, {"Open", "Closed"}));
    s.shutter = shutterFromString(shutter).value_or(Shutter::kClosed);
    return c;
}

Expected<DmdDeviceConfig> parseDmdBlock(const Json& block, const std::string& where) {
    auto opened = ConfigFields::open(
        block, where,
        {"backend", "transport", "vendor_id", "product_id", "serial", "host", "port", "mask_width",
         "mask_height", "mask_origin", "exposure_us", "upload_timeout_ms", "timeout_ms",
         "pixel_byte_order"});
    if (!opened) return fail(std::move(opened).error());
    const ConfigFields& f = *opened;
    CUP_TRY(requireBackend(f, "dlpc900"));
    DmdDeviceConfig c;
    std::string transport = "hidapi";
    CUP_TRY(f.readChoice("transport", transport, {"hidapi", "hid-tcp"}));
    c.transport = transport == "hid-tcp" ? DmdDeviceConfig::Transport::kHidTcp
                                         : DmdDeviceConfig::Transport::kHidapi;
    CUP_TRY(f.readHex16("vendor_id", c.usb.vendorId));
    CUP_TRY(f.readHex16("product_id", c.usb.productId));
    CUP_TRY(f.read("serial", c.usb.serial));
    CUP_TRY(f.read("host", c.tcp.host));
    CUP_TRY(f.read("port", c.tcp.port, 1, 65535));
    if (c.transport == DmdDeviceConfig::Transport::kHidTcp) {
        in_addr host{};
        if (::inet_pton(AF_INET, c.tcp.host.c_str(), &host) != 1 ||
            (ntohl(host.s_addr) >> 24) != 127) {
            return Error::invalidParams(f.field("host"), "a loopback IPv4 address (127.x.y.z)",
                                        c.tcp.host,
                                        "config " + f.field("host") +
                                            ": hid-tcp reaches a simulated DMD on loopback only, "
                                            "not " +
                                            c.tcp.host);
        }
    }
    DmdSettings& s = c.dmd.settings;
    CUP_TRY(f.read("mask_width", s.maskWidth, 1, s.geometry.width));
    CUP_TRY(f.read("mask_height", s.maskHeight, 1, s.geometry.height));
    if (f.has("mask_origin")) {
        std::array<double, 2> rowColumn{};
        CUP_TRY(f.readArray("mask_origin", rowColumn, 0, 1e5));
        const MaskOrigin origin{static_cast<std::size_t>(rowColumn[0]),
                                static_cast<std::size_t>(rowColumn[1])};
        if (std::floor(rowColumn[0]) != rowColumn[0] || std::floor(rowColumn[1]) != rowColumn[1] ||
            origin.row + s.maskHeight > s.geometry.height ||
            origin.column + s.maskWidth > s.geometry.width) {
            return Error::invalidParams(f.field("mask_origin"),
                                        "[row, column] in whole mirrors that keeps the " +
                                            std::to_string(s.maskHeight) + "×" +
                                            std::to_string(s.maskWidth) + " mask on the " +
                                            std::to_string(s.geometry.height) + "×" +
                                            std::to_string(s.geometry.width) + " array",
                                        f.raw("mask_origin").dump());
        }
        s.maskOrigin = origin;
    }
    std::int64_t exposureUs = s.exposureUs;
    CUP_TRY(f.read("exposure_us", exposureUs, 1, 0xFFFFFF));  // the LUT's 24-bit field
    s.exposureUs = static_cast<std::uint32_t>(exposureUs);
    CUP_TRY(readTimeout(f, "upload_timeout_ms", s.uploadTimeout));
    CUP_TRY(readTimeout(f, "timeout_ms", c.dmd.timeout));
    // Unverified on hardware (dmd_image.h): TI's reference order unless the lab says otherwise.
    std::string order(dlpc900::toString(c.dmd.pixelByteOrder));
    CUP_TRY(f.readChoice("pixel_byte_order", order,
                         {"ti_reference", "big_endian", "little_endian"}));
    c.dmd.pixelByteOrder = *dlpc900::parsePixelByteOrder(order);
    return c;
}

Expected<LabDeviceConfig> parseDeviceConfig(const Json& devices, const std::string& where) {
    auto opened = ConfigFields::open(devices, where, {"camera", "stage", "streak", "dmd"});
    if (!opened) return fail(std::move(opened).error());
    const ConfigFields& f = *opened;
    LabDeviceConfig c;
    if (f.has("camera")) {
        auto camera = parseCameraBlock(f.raw("camera"), f.field("camera"));
        if (!camera) return fail(std::move(camera).error());
        c.camera = std::move(*camera);
    }
    if (f.has("stage")) {
        auto stage = parseStageBlock(f.raw("stage"), f.field("stage"));
        if (!stage) return fail(std::move(stage).error());
        c.stage = std::move(*stage);
    }
    if (f.has("streak")) {
        auto streak = parseStreakBlock(f.raw("streak"), f.field("streak"));
        if (!streak) return fail(std::move(streak).error());
        c.streak = std::move(*streak);
    }
    if (f.has("dmd")) {
        auto dmd = parseDmdBlock(f.raw("dmd"), f.field("dmd"));
        if (!dmd) return fail(std::move(dmd).error());
        c.dmd = std::move(*dmd);
    }
    return c;
}

}  // namespace cup::drivers

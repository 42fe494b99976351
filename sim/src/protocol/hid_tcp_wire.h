#pragma once
// hid-tcp as the simulated DMD serves it (cupd's own carrier of DLPC900 HID reports over a
// loopback TCP stream; README "The simulated lab as a process"): every frame, in both
// directions, is 66 bytes — the marker 0xC9, the report ID 0, then the 64 report bytes. Written
// here apart from the driver's client, so that the hid-tcp tests check one against the other.
// Pure helpers: thread-safe.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

#include <cup/sim/protocol/dlpc900_manual.h>

namespace cup::sim::hidtcp {

inline constexpr std::uint8_t kMarker = 0xC9;
inline constexpr std::size_t kFrameBytes = 2 + dlpc900::kReportBytes;
using Frame = std::array<std::uint8_t, kFrameBytes>;

// A frame from the host: marker, then the output report as hidapi would write it (report ID
// first).
inline bool isFrame(const std::uint8_t* frame) {
    return frame[0] == kMarker && frame[1] == dlpc900::kReportId;
}

inline dlpc900::OutputReport outputReportOf(const std::uint8_t* frame) {
    dlpc900::OutputReport report{};
    std::copy(frame + 1, frame + kFrameBytes, report.begin());
    return report;
}

// A frame to the host: marker, report ID, the 64 input-report bytes.
inline Frame frameOf(const dlpc900::InputReport& report) {
    Frame frame{};
    frame[0] = kMarker;
    frame[1] = dlpc900::kReportId;
    std::copy(report.begin(), report.end(), frame.begin() + 2);
    return frame;
}

}  // namespace cup::sim::hidtcp

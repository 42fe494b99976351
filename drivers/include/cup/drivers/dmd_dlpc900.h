#pragma once
// The DLPC900 backend of the DMD driver: pattern-on-the-fly over any HidTransport.
// connect reads the firmware version and type and refuses anything but a DLP6500; an upload
// is stop → mode 3 → LUT definition → LUT configuration → init BMP load → BMP loads (ERLE) →
// latched-error check → start → status check. Thread-safe as Dmd.

#include <memory>

#include <cup/drivers/dmd.h>
#include <cup/drivers/dmd_image.h>
#include <cup/drivers/hid_transport.h>

namespace cup::drivers {

struct Dlpc900DmdConfig {
    std::string name = "dmd";
    Milliseconds timeout{2000};  // each call, and a connect's handshake
    DmdSettings settings;
    // How a pixel's three bytes go on the wire (dmd_image.h): TI's reference order unless
    // the lab finds its controller wants another (devices.dmd.pixel_byte_order).
    dlpc900::PixelByteOrder pixelByteOrder = dlpc900::PixelByteOrder::kTiReference;
};

std::unique_ptr<Dmd> makeDlpc900Dmd(Dlpc900DmdConfig config,
                                    std::unique_ptr<HidTransport> transport);

}  // namespace cup::drivers

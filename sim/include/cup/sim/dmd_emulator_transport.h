#pragma once
// The in-process HidTransport onto a Dlpc900Emulator (tests, the simulated lab in-process).
// The emulator must outlive the transport. Not thread-safe (hid_transport.h).
// HidTransport is the drivers' interface, implemented here; the reports it carries are the
// emulator's (dlpc900_manual.h), and the two report sizes are checked against each other
// where they meet (dmd_emulator_transport.cpp).

#include <memory>

#include <cup/drivers/hid_transport.h>
#include <cup/sim/dmd_emulator.h>

namespace cup::sim {

std::unique_ptr<drivers::HidTransport> makeEmulatorHidTransport(Dlpc900Emulator& emulator);

}  // namespace cup::sim

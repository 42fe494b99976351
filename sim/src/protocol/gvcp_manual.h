#pragma once
// The few GigE Vision control protocol facts the simulated camera's self-check needs (GigE
// Vision 2.x, "GVCP"): written here apart from the camera driver's probe, so that the sim does
// not check its camera with the code it is there to test. Big-endian throughout.
//   command: 0x42 flags(bit 0: ack wanted) command(2) length(2) req_id(2) payload
//   ack:     status(2) answer(2) length(2) ack_id(2) payload
// READMEM_CMD 0x0084 carries address(4) reserved(2) count(2); READMEM_ACK 0x0085 answers
// address(4) and the bytes. Constants only: thread-safe.

#include <cstddef>
#include <cstdint>

namespace cup::sim::gvcp {

inline constexpr std::uint16_t kControlPort = 3956;
inline constexpr std::uint8_t kKey = 0x42;
inline constexpr std::uint8_t kFlagAckWanted = 0x01;
inline constexpr std::uint16_t kReadMemoryCommand = 0x0084;
inline constexpr std::uint16_t kReadMemoryAck = 0x0085;
inline constexpr std::uint16_t kStatusSuccess = 0x0000;
inline constexpr std::size_t kHeaderBytes = 8;
// Bootstrap registers: the serial number, 16 bytes of text (Aravis' fake camera: DeviceID).
inline constexpr std::uint32_t kSerialNumberRegister = 0x00D8;
inline constexpr std::uint16_t kSerialNumberBytes = 16;

}  // namespace cup::sim::gvcp

#include <cup/daemon/array_encoding.h>

#include <bit>
#include <cstring>

namespace cup::daemon {
namespace {

// The values are copied as they lie in memory, and the descriptors say little-endian.
static_assert(std::endian::native == std::endian::little,
              ".npy output assumes a little-endian host");

// NEP 1 / numpy.lib.format version 1.0: magic, version, header length, then a Python dict
// literal padded with spaces and a newline so that the data starts on a 64-byte boundary.
std::vector<std::uint8_t> npy(const std::vector<std::size_t>& shape, const char* descr,
                              const void* data, std::size_t count, std::size_t elementSize) {
    std::size_t product = 1;
    for (std::size_t d : shape) product *= d;
    if (product != count) return {};

    std::string dims;
    for (std::size_t d : shape) dims += std::to_string(d) + ", ";
    if (shape.size() > 1)
        dims.resize(dims.size() - 2);  // (3, 4); a 1-D shape keeps "(5,)"
    else if (shape.size() == 1)
        dims.resize(dims.size() - 1);
    std::string header = std::string("{'descr': '") + descr +
                         "', 'fortran_order': False, 'shape': (" + dims + "), }";
    constexpr std::size_t kPrefix = 10;  // magic (6) + version (2) + length (2)
    const std::size_t total = (kPrefix + header.size() + 1 + 63) / 64 * 64;
    header.append(total - kPrefix - header.size() - 1, ' ');
    header += '\n';
    if (header.size() > 0xFFFF) return {};  // version 1.0's limit; thousands of dimensions

    std::vector<std::uint8_t> out(total + count * elementSize);
    const std::uint8_t magic[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
    std::memcpy(out.data(), magic, sizeof magic);
    out[8] = static_cast<std::uint8_t>(header.size() & 0xFF);
    out[9] = static_cast<std::uint8_t>(header.size() >> 8);
    std::memcpy(out.data() + kPrefix, header.data(), header.size());
    if (count != 0) std::memcpy(out.data() + total, data, count * elementSize);
    return out;
}

}  // namespace

std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   const std::vector<std::uint16_t>& values) {
    return npy(shape, "<u2", values.data(), values.size(), sizeof(std::uint16_t));
}

std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   const std::vector<std::uint8_t>& values) {
    return npy(shape, "|u1", values.data(), values.size(), 1);
}

std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   const std::vector<float>& values) {
    return npy(shape, "<f4", values.data(), values.size(), sizeof(float));
}

std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   std::span<const float> values) {
    return npy(shape, "<f4", values.data(), values.size(), sizeof(float));
}

}  // namespace cup::daemon

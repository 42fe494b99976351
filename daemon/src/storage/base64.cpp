#include <cup/daemon/array_encoding.h>

#include <array>

namespace cup::daemon {
namespace {

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
constexpr int kInvalid = -1;

constexpr std::array<int, 256> decodeTable() {
    std::array<int, 256> table{};
    for (auto& v : table) v = kInvalid;
    for (int i = 0; i < 64; ++i) table[static_cast<unsigned char>(kAlphabet[i])] = i;
    return table;
}
constexpr std::array<int, 256> kDecode = decodeTable();

Error badBase64(std::size_t offset, const std::string& why) {
    Error e = Error::invalidParams(
        "data", "base64 (RFC 4648, padded)", "offset " + std::to_string(offset),
        "invalid base64 at offset " + std::to_string(offset) + ": " + why);
    e.data["offset"] = static_cast<std::int64_t>(offset);
    return e;
}

}  // namespace

std::string base64Encode(std::span<const std::uint8_t> bytes) {
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    std::size_t i = 0;
    for (; i + 3 <= bytes.size(); i += 3) {
        const std::uint32_t v =
            (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8) | bytes[i + 2];
        out += kAlphabet[(v >> 18) & 63];
        out += kAlphabet[(v >> 12) & 63];
        out += kAlphabet[(v >> 6) & 63];
        out += kAlphabet[v & 63];
    }
    const std::size_t rest = bytes.size() - i;
    if (rest != 0) {
        std::uint32_t v = std::uint32_t{bytes[i]} << 16;
        if (rest == 2) v |= std::uint32_t{bytes[i + 1]} << 8;
        out += kAlphabet[(v >> 18) & 63];
        out += kAlphabet[(v >> 12) & 63];
        out += rest == 2 ? kAlphabet[(v >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

std::string base64Encode(const std::vector<std::uint8_t>& bytes) {
    return base64Encode(std::span<const std::uint8_t>(bytes));
}

Expected<std::vector<std::uint8_t>> base64Decode(const std::string& text) {
    if (text.size() % 4 != 0) {
        return badBase64(text.size(),
                         "length " + std::to_string(text.size()) + " is not a multiple of 4");
    }
    std::vector<std::uint8_t> out;
    out.reserve(text.size() / 4 * 3);
    for (std::size_t i = 0; i < text.size(); i += 4) {
        const bool lastQuad = i + 4 == text.size();
        int pad = 0;
        if (lastQuad && text[i + 3] == '=') pad = text[i + 2] == '=' ? 2 : 1;
        std::uint32_t v = 0;
        for (std::size_t j = 0; j < 4; ++j) {
            const char c = text[i + j];
            if (j >= 4 - static_cast<std::size_t>(pad)) {
                v <<= 6;
                continue;
            }
            const int d = kDecode[static_cast<unsigned char>(c)];
            if (d == kInvalid) {
                return badBase64(
                    i + j, c == '=' ? "padding before the end" : "character outside the alphabet");
            }
            v = (v << 6) | static_cast<std::uint32_t>(d);
        }
        // Canonical form only: the bits the padding drops must be zero.
        if ((pad == 1 && (v & 0xFF) != 0) || (pad == 2 && (v & 0xFFFF) != 0)) {
            return badBase64(i + 3 - static_cast<std::size_t>(pad),
                             "non-zero bits before the padding");
        }
        out.push_back(static_cast<std::uint8_t>(v >> 16));
        if (pad < 2) out.push_back(static_cast<std::uint8_t>(v >> 8));
        if (pad < 1) out.push_back(static_cast<std::uint8_t>(v));
    }
    return out;
}

}  // namespace cup::daemon

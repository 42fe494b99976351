#include "base64.h"

#include <array>
#include <cstdint>

namespace cup::cupctl {

namespace {

constexpr std::array<std::int8_t, 256> makeTable() {
    std::array<std::int8_t, 256> table{};
    for (auto& v : table) v = -1;
    constexpr std::string_view alphabet =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (std::size_t k = 0; k < alphabet.size(); ++k) {
        table[static_cast<unsigned char>(alphabet[k])] = static_cast<std::int8_t>(k);
    }
    return table;
}

constexpr auto kTable = makeTable();

Error invalid(std::size_t offset, const std::string& why) {
    Error e{ErrorCode::kInternal,
            "cupd sent data that is not valid base64 (" + why + " at offset " +
                std::to_string(offset) + ")",
            {}};
    e.data["offset"] = static_cast<std::int64_t>(offset);
    return e;
}

}  // namespace

Expected<std::string> decodeBase64(std::string_view text) {
    std::string out;
    out.reserve(text.size() / 4 * 3);
    std::uint32_t group = 0;
    int have = 0;     // sextets in `group`
    int padding = 0;  // '=' seen
    for (std::size_t k = 0; k < text.size(); ++k) {
        const char c = text[k];
        if (c == '\n' || c == '\r') continue;
        if (c == '=') {
            if (have < 2) return invalid(k, "padding too early");
            ++padding;
            if (have + padding > 4) return invalid(k, "too much padding");
            continue;
        }
        if (padding > 0) return invalid(k, "data after padding");
        const std::int8_t v = kTable[static_cast<unsigned char>(c)];
        if (v < 0) return invalid(k, "a character outside the alphabet");
        group = (group << 6) | static_cast<std::uint32_t>(v);
        if (++have == 4) {
            out.push_back(static_cast<char>((group >> 16) & 0xFF));
            out.push_back(static_cast<char>((group >> 8) & 0xFF));
            out.push_back(static_cast<char>(group & 0xFF));
            group = 0;
            have = 0;
        }
    }
    if (padding > 0) {
        if (have + padding != 4) return invalid(text.size(), "wrong padding");
    } else if (have != 0) {
        return invalid(text.size(), "a length that is no multiple of 4");
    }
    if (have == 2) {
        out.push_back(static_cast<char>((group >> 4) & 0xFF));
    } else if (have == 3) {
        out.push_back(static_cast<char>((group >> 10) & 0xFF));
        out.push_back(static_cast<char>((group >> 2) & 0xFF));
    }
    return out;
}

}  // namespace cup::cupctl

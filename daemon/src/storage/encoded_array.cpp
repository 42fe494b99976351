#include <cup/daemon/array_encoding.h>

namespace cup::daemon {

nlohmann::json encodedArray(const std::vector<std::size_t>& shape, const std::string& dtype,
                            const std::string& format, const std::vector<std::uint8_t>& bytes) {
    return {{"shape", shape},
            {"dtype", dtype},
            {"encoding", "base64"},
            {"format", format},
            {"data", base64Encode(bytes)}};
}

}  // namespace cup::daemon

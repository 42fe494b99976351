#pragma once
// Standard base64 (RFC 4648 §4, with padding) as shot.data sends its arrays.

#include <string>
#include <string_view>

#include <cup/core/expected.h>

namespace cup::cupctl {

// The bytes `text` encodes; line breaks are skipped, anything else outside the alphabet, a
// wrong length or misplaced padding is an error naming the offset.
Expected<std::string> decodeBase64(std::string_view text);

}  // namespace cup::cupctl

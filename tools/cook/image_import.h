// Image import for the content tool: PNG, JPEG, TGA, BMP (anything stb_image decodes),
// 8- or 16-bit, grey, grey+alpha, RGB or RGBA, any size up to the pack's limit. Colour is
// taken as sRGB-encoded and converted to linear light; alpha stays linear.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/error.h"
#include "triage/image.h"

namespace triage::cook {

struct ImportInfo {
  int channels_in_file = 0;
  bool sixteen_bit = false;
};

// ImageDecodeFailed (with stb's reason in `detail`), ImageTooLarge.
Error decode_image(const uint8_t* data, size_t bytes, ImageF& out, ImportInfo* info = nullptr,
                   std::string* detail = nullptr);
// FileNotFound / FileReadFailed, then as decode_image.
Error load_image(const std::string& path, ImageF& out, ImportInfo* info = nullptr,
                 std::string* detail = nullptr);

}  // namespace triage::cook

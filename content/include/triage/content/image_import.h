// Image import for the content tool: PNG, JPEG, TGA, BMP (anything stb_image decodes),
// 8- or 16-bit, grey, grey+alpha, RGB or RGBA, any size up to the limits below. Colour is
// taken as sRGB-encoded and converted to linear light; alpha stays linear.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/content/image.h"
#include "triage/error.h"

namespace triage::content {

struct ImportInfo {
  int channels_in_file = 0;
  bool sixteen_bit = false;
};

// At most 16384 texels a side and 2^26 texels in all (the cook keeps float levels: 1 GiB).
inline constexpr uint64_t kMaxImportTexels = uint64_t(1) << 26;
// A file's header may claim at most this many texels per byte of the file (a truncated file
// otherwise decodes past its end).
inline constexpr uint64_t kMaxTexelsPerFileByte = 16384;

// ImageDecodeFailed (with stb's reason in `detail`, or a header claiming more texels than the
// file could hold), ImageTooLarge (beyond either limit above).
Error decode_image(const uint8_t* data, size_t bytes, ImageF& out, ImportInfo* info = nullptr,
                   std::string* detail = nullptr);
// FileNotFound / FileReadFailed, then as decode_image.
Error load_image(const std::string& path, ImageF& out, ImportInfo* info = nullptr,
                 std::string* detail = nullptr);

}  // namespace triage::content

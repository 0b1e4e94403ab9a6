#include "triage/content/image_import.h"

#include <stb_image.h>

#include <cstring>
#include <limits>

#include "triage/color.h"
#include "triage/pack_format.h"
#include "triage/platform/file.h"

namespace triage::content {

namespace {

// PNG: every chunk's length must fit in what is left of the file. stb_image grows its buffer
// for the compressed data to a chunk's claimed length before it reads the chunk (found by
// fuzz_image: a 164-byte PNG whose second IDAT claims 1.5 GB made it realloc 2 GB).
bool png_chunks_fit(const uint8_t* data, size_t bytes, std::string* detail) {
  static constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  if (bytes < 8 || std::memcmp(data, kSignature, 8) != 0) return true;  // not a PNG
  size_t at = 8;
  while (at + 8 <= bytes) {
    const uint32_t length = uint32_t(data[at]) << 24 | uint32_t(data[at + 1]) << 16 |
                            uint32_t(data[at + 2]) << 8 | uint32_t(data[at + 3]);
    const bool iend = std::memcmp(data + at + 4, "IEND", 4) == 0;
    // Length, type, data, CRC.
    if (uint64_t(length) + 12 > bytes - at) {
      if (detail)
        *detail = "PNG chunk at byte " + std::to_string(at) + " claims " + std::to_string(length) +
                  " bytes, more than the " + std::to_string(bytes - at) +
                  " left in the file: the file is truncated or corrupt";
      return false;
    }
    if (iend) break;
    at += size_t(length) + 12;
  }
  return true;
}

}  // namespace

Error decode_image(const uint8_t* data, size_t bytes, ImageF& out, ImportInfo* info, std::string* detail) {
  if (bytes == 0 || bytes > size_t(std::numeric_limits<int>::max())) {
    if (detail) *detail = bytes == 0 ? "empty file" : "file too large to decode";
    return bytes == 0 ? Error::ImageDecodeFailed : Error::ImageTooLarge;
  }
  int w = 0, h = 0, comp = 0;
  const int len = int(bytes);
  // Dimensions first, so an oversized image is refused before anything is decoded.
  if (!stbi_info_from_memory(data, len, &w, &h, &comp)) {
    if (detail) *detail = std::string("not a decodable image: ") + stbi_failure_reason();
    return Error::ImageDecodeFailed;
  }
  if (w <= 0 || h <= 0) {
    if (detail) *detail = "image has no pixels";
    return Error::ImageDecodeFailed;
  }
  if (uint32_t(w) > pack::kMaxTextureDim || uint32_t(h) > pack::kMaxTextureDim) {
    if (detail)
      *detail = std::to_string(w) + "x" + std::to_string(h) + " exceeds the pack limit of " +
                std::to_string(pack::kMaxTextureDim) + " texels per side";
    return Error::ImageTooLarge;
  }
  // The cook holds an image and its levels in float (16 bytes a texel): more than 2^26 texels
  // (8192², or 16384 x 4096) is refused before decoding.
  const uint64_t texels = uint64_t(w) * uint64_t(h);
  if (texels > kMaxImportTexels) {
    if (detail)
      *detail = std::to_string(w) + "x" + std::to_string(h) + " is " + std::to_string(texels) +
                " texels, over the cook's limit of " + std::to_string(kMaxImportTexels) + " per image";
    return Error::ImageTooLarge;
  }
  // A header that claims far more texels than the file could hold is a truncated or corrupt
  // file: stb_image would decode BMP and TGA past their end as zeros (found by fuzz_image: a
  // 1 KB BMP claiming 16000 x 12000 cost 3.7 GB and 13 s). No real image comes near the
  // bound: even a 1-bit PNG of one colour stores about 8 000 texels a byte.
  if (texels > kMaxTexelsPerFileByte * uint64_t(bytes)) {
    if (detail)
      *detail = std::to_string(w) + "x" + std::to_string(h) + " texels cannot be in " +
                std::to_string(bytes) + " bytes: the file is truncated or corrupt";
    return Error::ImageDecodeFailed;
  }
  if (!png_chunks_fit(data, bytes, detail)) return Error::ImageDecodeFailed;
  const bool is16 = stbi_is_16_bit_from_memory(data, len) != 0;
  if (info) {
    info->channels_in_file = comp;
    info->sixteen_bit = is16;
  }
  // The float image is made only once the data has decoded: a truncated file whose header
  // claims 16 000 x 12 000 texels (found by fuzz_image) must not cost 3 GB first.
  int dw = 0, dh = 0, dc = 0;
  if (is16) {
    stbi_us* px = stbi_load_16_from_memory(data, len, &dw, &dh, &dc, 4);
    if (!px) {
      if (detail) *detail = std::string("decode failed: ") + stbi_failure_reason();
      return Error::ImageDecodeFailed;
    }
    ImageF img{uint32_t(w), uint32_t(h)};
    for (size_t i = 0; i < img.texel_count(); ++i) {
      for (int c = 0; c < 3; ++c) img.texels[i * 4 + c] = srgb_to_linear(float(px[i * 4 + c]) / 65535.0f);
      img.texels[i * 4 + 3] = float(px[i * 4 + 3]) / 65535.0f;
    }
    stbi_image_free(px);
    out = std::move(img);
  } else {
    stbi_uc* px = stbi_load_from_memory(data, len, &dw, &dh, &dc, 4);
    if (!px) {
      if (detail) *detail = std::string("decode failed: ") + stbi_failure_reason();
      return Error::ImageDecodeFailed;
    }
    ImageF img{uint32_t(w), uint32_t(h)};
    const float* lut = srgb8_to_linear_table();
    for (size_t i = 0; i < img.texel_count(); ++i) {
      for (int c = 0; c < 3; ++c) img.texels[i * 4 + c] = lut[px[i * 4 + c]];
      img.texels[i * 4 + 3] = float(px[i * 4 + 3]) / 255.0f;
    }
    stbi_image_free(px);
    out = std::move(img);
  }
  return Error::Ok;
}

Error load_image(const std::string& path, ImageF& out, ImportInfo* info, std::string* detail) {
  std::vector<uint8_t> bytes;
  if (Error e = platform::read_file(path, bytes); e != Error::Ok) {
    if (detail) *detail = path;
    return e;
  }
  return decode_image(bytes.data(), bytes.size(), out, info, detail);
}

}  // namespace triage::content

#include "triage/platform/png.h"

#include <stb_image_write.h>

#include <vector>

#include "triage/platform/file.h"

namespace triage::platform {

namespace {
void append(void* ctx, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(ctx);
  const auto* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}
}  // namespace

Error write_png(const std::string& path, int width, int height, int channels, const uint8_t* pixels,
                std::string* detail) {
  if (width <= 0 || height <= 0 || channels < 1 || channels > 4 || !pixels) return Error::InvalidArgument;
  std::vector<uint8_t> encoded;
  if (!stbi_write_png_to_func(&append, &encoded, width, height, channels, pixels, width * channels)) {
    if (detail) *detail = "PNG encoder failed";
    return Error::FileWriteFailed;
  }
  return write_file_atomic(path, encoded.data(), encoded.size(), detail);
}

}  // namespace triage::platform

// libFuzzer target: the image import (PNG, JPEG, TGA, BMP, … through stb_image, 8 and 16 bit,
// grey to RGBA), checked against the pack's size limits. It must give an error or an image.
#include <cstdint>
#include <string>

#include "triage/content/image_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  triage::content::ImageF image;
  triage::content::ImportInfo info;
  std::string detail;
  (void)triage::content::decode_image(data, size, image, &info, &detail);
  return 0;
}

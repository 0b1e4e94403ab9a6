// PNG output (stb_image_write from libstb), written atomically.
#pragma once

#include <cstdint>
#include <string>

#include "triage/error.h"

namespace triage::platform {

// `channels` 1..4, rows top-down, tightly packed. FileWriteFailed / InvalidArgument.
Error write_png(const std::string& path, int width, int height, int channels, const uint8_t* pixels,
                std::string* detail = nullptr);

}  // namespace triage::platform

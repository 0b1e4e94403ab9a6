#include "triage/pack_format.h"

#include <algorithm>

namespace triage::pack {

bool parse_format_names(const std::string& list, uint32_t* mask, std::string* why) {
  uint32_t m = 0;
  size_t at = 0;
  while (at <= list.size()) {
    const size_t comma = std::min(list.find(',', at), list.size());
    const std::string name = list.substr(at, comma - at);
    const FormatInfo* f = nullptr;
    for (const FormatInfo& info : kFormats)
      if (name == info.name) f = &info;
    if (!f) {
      if (why) *why = "unknown texture format '" + name + "' (known: rgba8, astc4x4, astc6x6, astc8x8)";
      return false;
    }
    if (m >> f->code & 1u) {
      if (why) *why = "texture format '" + name + "' is listed twice";
      return false;
    }
    m |= 1u << f->code;
    at = comma + 1;
  }
  *mask = m;
  return true;
}

}  // namespace triage::pack

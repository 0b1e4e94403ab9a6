// libFuzzer target: the JSON scene parser (triage-cook's scene.json). Any text is parsed; it
// must give a SceneInvalid with its reason or a scene — never crash or hang.
#include <cstdint>
#include <string>
#include <vector>

#include "triage/content/scene_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  triage::content::SceneDoc doc;
  std::string detail;
  std::vector<std::string> warnings;
  // Texture files are looked up relative to this name: none exist under /nonexistent.
  (void)triage::content::parse_scene(text, "/nonexistent/fuzz.json", doc, &detail, &warnings);
  return 0;
}

// libFuzzer target: the OBJ + MTL import. The input is the OBJ text, then optionally a NUL
// byte and the MTL text its mtllib lines read. It must give an error or polygons — never crash.
#include <cstdint>
#include <cstring>
#include <string>

#include "triage/content/obj_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const char* text = reinterpret_cast<const char*>(data);
  const void* nul = size ? std::memchr(text, 0, size) : nullptr;  // memchr must not see a null pointer
  const size_t obj_size = nul ? size_t(static_cast<const char*>(nul) - text) : size;
  const std::string obj(text, obj_size);
  const std::string mtl = nul ? std::string(text + obj_size + 1, size - obj_size - 1) : std::string();
  triage::content::ObjScene scene;
  std::string detail;
  (void)triage::content::parse_obj(obj, mtl, scene, &detail);
  return 0;
}

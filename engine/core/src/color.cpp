#include "triage/color.h"

namespace triage {

const float* srgb8_to_linear_table() {
  struct Table {
    float v[256];
    Table() {
      for (int i = 0; i < 256; ++i) v[i] = srgb_to_linear(float(i) / 255.0f);
    }
  };
  static const Table table;  // built once, on first use (thread-safe static init)
  return table.v;
}

}  // namespace triage

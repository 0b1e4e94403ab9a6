// The engine's overlay (docs/viewer.md): text and bars drawn over whatever framebuffer is
// bound, for the viewer's budget HUD and legends. Text is stb_easy_font's (libstb-dev) glyph
// quads; every position is in pixels from the top-left corner of the framebuffer. All storage
// (the CPU quad array, stb_easy_font's scratch, one vertex and one index buffer charged to the
// Buffers budget) is made in init(): a frame holds at most kMaxQuads quads and what does not
// fit is dropped and counted, never allocated.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <memory>

#include "triage/error.h"
#include "triage/gpu_memory.h"

namespace triage::gpu {

class Hud {
 public:
  static constexpr uint32_t kMaxQuads = 16384;

  ~Hud();
  // Needs a current GLES 3 context. `gpu` (optional): the account the buffers are charged to.
  [[nodiscard]] Error init(GpuMemory* gpu = nullptr);
  void release();

  // Starts a frame over a framebuffer of width × height pixels.
  void begin(uint32_t width, uint32_t height);
  // A filled rectangle (RGBA, 0..1, blended over what is there).
  void rect(float x, float y, float w, float h, const float rgba[4]);
  // Text at (x, y), `scale` × stb_easy_font's size; returns its width in pixels.
  float text(float x, float y, const char* s, const float rgba[4], float scale = 1.0f);
  // A budget bar w × h: its frame, the part `used` / `limit` filled with `fill`, a white tick at
  // `peak` / `limit` (both clamped to the bar). limit 0 draws an empty frame.
  void bar(float x, float y, float w, float h, uint64_t used, uint64_t peak, uint64_t limit,
           const float fill[4]);
  // Draws the frame's quads into the bound framebuffer. GlError where GL reports one.
  [[nodiscard]] Error end();

  uint32_t quads() const { return quads_; }
  uint64_t dropped() const { return dropped_; }  // quads that did not fit, since init()

 private:
  struct Vertex {
    float x, y;
    uint8_t rgba[4];
  };
  void quad(float x0, float y0, float x1, float y1, const uint8_t rgba[4]);

  std::unique_ptr<Vertex[]> vertices_;  // kMaxQuads × 4
  std::unique_ptr<char[]> scratch_;     // stb_easy_font's output for one call
  uint32_t quads_ = 0, width_ = 1, height_ = 1;
  uint64_t dropped_ = 0;
  GLuint program_ = 0, vao_ = 0, vbo_ = 0, ibo_ = 0;
  GLint u_size_ = -1;
  GpuMemory* gpu_ = nullptr;
};

}  // namespace triage::gpu

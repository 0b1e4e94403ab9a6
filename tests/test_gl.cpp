// Headless GLES 3 through EGL: a known pattern into an FBO, read back and compared
// exactly; pack levels streamed into GL storage and fetched back texel for texel.
#include <gtest/gtest.h>

#include "support/gl_fetch.h"
#include "support/gl_suite.h"
#include "support/test_images.h"
#include "triage/pack_reader.h"
#include "triage/platform/egl_context.h"
#include "triage/platform/gl.h"

using namespace triage;
using namespace triage::content;

namespace {
const char* const kVs = platform::kFullscreenTriangleVertexShader;

// Colour from the pixel's integer coordinates: exactly representable in 8 bits.
const char* kPatternFs = R"(#version 300 es
precision highp float;
precision highp int;
out vec4 o;
void main() {
  ivec2 c = ivec2(gl_FragCoord.xy);
  o = vec4(float(c.x & 255), float(c.y & 255), float((c.x ^ c.y) & 255), 255.0) / 255.0;
}
)";

class Gl : public test::GlSuite {};
}  // namespace

TEST_F(Gl, ReportsRendererStrings) {
  EXPECT_FALSE(gl_->info().renderer.empty());
  EXPECT_NE(gl_->info().version.find("OpenGL ES 3"), std::string::npos) << gl_->info().version;
}

TEST_F(Gl, KnownPatternReadsBackExactly) {
  const int w = 300, h = 200;  // > 256 so the wrap of the pattern is exercised
  platform::RenderTarget rt;
  ASSERT_EQ(rt.create(w, h, /*srgb=*/false), Error::Ok);
  std::string log;
  const GLuint prog = platform::build_program(kVs, kPatternFs, &log);
  ASSERT_NE(prog, 0u) << log;
  GLuint vao = 0;
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  rt.bind();
  glUseProgram(prog);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  std::vector<uint8_t> px;
  ASSERT_EQ(rt.read_rgba(px), Error::Ok);
  size_t mismatches = 0;
  for (int y = 0; y < h; ++y) {
    const int gy = h - 1 - y;  // read_rgba returns top-down rows
    for (int x = 0; x < w; ++x) {
      const uint8_t* p = &px[(size_t(y) * w + x) * 4];
      if (p[0] != (x & 255) || p[1] != (gy & 255) || p[2] != ((x ^ gy) & 255) || p[3] != 255) ++mismatches;
    }
  }
  EXPECT_EQ(mismatches, 0u);
  glDeleteProgram(prog);
  glDeleteVertexArrays(1, &vao);
  EXPECT_TRUE(platform::gl_check_error("pattern test", __FILE__, __LINE__));
}

TEST_F(Gl, PackLevelsStreamIntoStorageTexelForTexel) {
  const std::vector<uint8_t> bytes = test::make_pack({{24, 12}});
  std::vector<uint8_t> arena_mem(4 << 20);
  LinearArena arena(arena_mem.data(), arena_mem.size());
  MemorySource src(bytes.data(), bytes.size());
  PackReader pack;
  ASSERT_EQ(pack.open(src, arena, resolve_desc(EngineDesc{}).value), Error::Ok);
  const pack::TextureRecord& t = pack.texture(0);
  // Resident sub-pyramid from level 1 down (level 0 dropped, as the allocator would).
  const uint32_t first = 1;
  const GLuint tex = platform::create_texture_storage(pack.level(0, first).width, pack.level(0, first).height,
                                                      t.level_count - first);
  std::vector<std::vector<uint8_t>> levels;
  for (uint32_t m = first; m < t.level_count; ++m) {
    const pack::LevelRecord& lv = pack.level(0, m);
    levels.emplace_back(lv.raw_bytes);
    ASSERT_EQ(pack.read_level(0, m, levels.back().data(), lv.raw_bytes, arena), Error::Ok);
    platform::upload_texture_level(tex, m - first, lv.width, lv.height, levels.back().data());
  }
  std::string log;
  const GLuint prog = platform::build_program(kVs, test::kFetchFs, &log);
  ASSERT_NE(prog, 0u) << log;
  GLuint vao = 0;
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  for (uint32_t m = first; m < t.level_count; ++m) {
    const pack::LevelRecord& lv = pack.level(0, m);
    platform::RenderTarget rt;  // sRGB target: texelFetch decodes, the target re-encodes
    ASSERT_EQ(rt.create(int(lv.width), int(lv.height), /*srgb=*/true), Error::Ok);
    rt.bind();
    glUseProgram(prog);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, tex);
    glUniform1i(glGetUniformLocation(prog, "u_tex"), 0);
    glUniform1i(glGetUniformLocation(prog, "u_level"), GLint(m - first));
    glDrawArrays(GL_TRIANGLES, 0, 3);
    std::vector<uint8_t> px;
    ASSERT_EQ(rt.read_rgba(px), Error::Ok);
    const std::vector<uint8_t>& want = levels[m - first];
    int worst = 0;
    for (uint32_t y = 0; y < lv.height; ++y)
      for (uint32_t x = 0; x < lv.width * 4; ++x) {
        // GL row y (bottom-up) is texture row y; read_rgba flipped it to row h-1-y.
        const int got = px[(size_t(lv.height - 1 - y) * lv.width * 4) + x];
        worst = std::max(worst, std::abs(got - int(want[size_t(y) * lv.width * 4 + x])));
      }
    EXPECT_EQ(worst, 0) << "level " << m;
  }
  glDeleteTextures(1, &tex);
  glDeleteProgram(prog);
  glDeleteVertexArrays(1, &vao);
  EXPECT_TRUE(platform::gl_check_error("stream test", __FILE__, __LINE__));
}

TEST_F(Gl, ExtensionQueryFindsListedExtensionsOnly) {
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  ASSERT_GT(n, 0);
  const char* first = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, 0));
  EXPECT_TRUE(platform::gl_has_extension(first));
  EXPECT_FALSE(platform::gl_has_extension("GL_TRIAGE_no_such_extension"));
  EXPECT_FALSE(platform::gl_has_extension(""));
}

// A minimal fixed-budget game loop on Triage's public API (docs/api.md): load a pack, walk
// one of its camera paths at a fixed frame rate, and print every budget's use each second
// of path time. In a window where one can be had (built with SDL2, and a display to open it
// on): the window's GLES 3 context is made current, and every frame the renderer's image is
// presented into the window's framebuffer; headless otherwise (platform::HeadlessGl), or with
// --headless.
//
//   triage-game-loop PACK [PATH] [--pool-mib M] [--envmap-slots K] [--policy P] [--frames N] [--headless]
#if TRIAGE_GAME_LOOP_WINDOW
#include <SDL.h>
#endif

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "triage/platform/egl_context.h"
#include "triage/renderer.h"

namespace {

void print_budget(const triage::BudgetStats& b, double unit, const char* unit_name) {
  std::printf("  %-16s %9.1f of %9.1f %s (peak %.1f)\n", b.name, double(b.used) / unit,
              double(b.limit) / unit, unit_name, double(b.peak) / unit);
}

int fail(const char* what, triage::Error e, const char* detail = "") {
  std::fprintf(stderr, "triage-game-loop: error: %s: %s: %s %s\n", what, triage::error_name(e),
               triage::error_message(e), detail);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: triage-game-loop PACK [PATH] [--pool-mib M] [--envmap-slots K] "
                 "[--policy perceptual|screen-size|visible-lru|gold] [--frames N]\n");
    return 2;
  }
  triage::RendererDesc desc;
  desc.pack_path = argv[1];
  desc.engine.texture_pool_bytes = 16ull << 20;  // the console's texture memory
  const char* path_name = nullptr;
  long max_frames = -1;
  bool headless = false;
  for (int i = 2; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--pool-mib") && has_value) {
      desc.engine.texture_pool_bytes = std::strtoull(argv[++i], nullptr, 10) << 20;
    } else if (!std::strcmp(argv[i], "--envmap-slots") && has_value) {
      desc.engine.envmap_slots = uint32_t(std::strtoul(argv[++i], nullptr, 10));
    } else if (!std::strcmp(argv[i], "--policy") && has_value) {
      if (!triage::parse_policy(argv[++i], &desc.policy))
        return fail("--policy", triage::Error::InvalidArgument);
    } else if (!std::strcmp(argv[i], "--frames") && has_value) {
      max_frames = std::strtol(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--headless")) {
      headless = true;
    } else if (argv[i][0] != '-' && !path_name) {
      path_name = argv[i];
    } else {
      std::fprintf(stderr, "triage-game-loop: unknown argument '%s'\n", argv[i]);
      return 2;
    }
  }

  // The platform layer supplies the context; the renderer never sees a GL type. A window's
  // where there is a display, else a headless one.
  triage::platform::HeadlessGl gl;
#if TRIAGE_GAME_LOOP_WINDOW
  SDL_Window* window = nullptr;
  SDL_GLContext context = nullptr;
  SDL_SetHint(SDL_HINT_VIDEO_X11_FORCE_EGL, "1");
  const char* driver = !headless && SDL_Init(SDL_INIT_VIDEO) == 0 ? SDL_GetCurrentVideoDriver() : nullptr;
  if (driver && (!std::strcmp(driver, "offscreen") || !std::strcmp(driver, "dummy"))) {
    SDL_Quit();  // SDL's fallbacks show nothing: no window to be had
    driver = nullptr;
  }
  if (driver) {
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_PROFILE_MASK, SDL_GL_CONTEXT_PROFILE_ES);
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 0);
    SDL_GL_SetAttribute(SDL_GL_FRAMEBUFFER_SRGB_CAPABLE, 1);
    window = SDL_CreateWindow("triage-game-loop", SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED,
                              int(desc.width), int(desc.height), SDL_WINDOW_OPENGL);
    context = window ? SDL_GL_CreateContext(window) : nullptr;
    if (!context) {
      std::printf("no window (%s): headless\n", SDL_GetError());
      if (window) SDL_DestroyWindow(window);
      window = nullptr;
      SDL_Quit();
    }
  }
  if (window)
    std::printf("window: %ux%u, SDL video driver %s\n", desc.width, desc.height, SDL_GetCurrentVideoDriver());
#else
  const void* window = nullptr;
  (void)headless;
#endif
  if (!window) {
    if (triage::Error e = gl.create(); e != triage::Error::Ok) return fail("EGL", e);
    std::printf("GL_RENDERER: %s (headless)\n", gl.info().renderer.c_str());
  }

  // Everything is allocated here; nothing in the loop below allocates.
  std::unique_ptr<triage::Renderer> renderer;
  char detail[256] = "";
  if (triage::Error e = triage::Renderer::create(desc, &renderer, detail, sizeof detail);
      e != triage::Error::Ok)
    return fail(desc.pack_path, e, detail);
  const int32_t path = path_name ? renderer->find_path(path_name) : 0;
  if (path < 0 || uint32_t(path) >= renderer->path_count())
    return fail(path_name ? path_name : "the pack", triage::Error::InvalidArgument,
                "has no such camera path");

  const float fps = 30.0f, duration = renderer->path_duration(uint32_t(path));
  std::printf("walking '%s' (%.1f s) with policy %s\n", renderer->path_name(uint32_t(path)), double(duration),
              triage::policy_name(renderer->policy()));
  for (long frame = 0; max_frames < 0 || frame < max_frames; ++frame) {
    const float t = float(frame) / fps;
    if (t > duration) break;
    triage::CameraPose pose;
    if (triage::Error e = renderer->path_pose(uint32_t(path), t, &pose); e != triage::Error::Ok)
      return fail("path", e);
    if (triage::Error e = renderer->set_camera(pose); e != triage::Error::Ok) return fail("camera", e);
    if (triage::Error e = renderer->draw(); e != triage::Error::Ok) return fail("draw", e);
#if TRIAGE_GAME_LOOP_WINDOW
    if (window) {  // the frame into the window, then swap; a closed window ends the loop
      int w = 0, h = 0;
      SDL_GL_GetDrawableSize(window, &w, &h);
      if (triage::Error e = renderer->present(0, uint32_t(w), uint32_t(h)); e != triage::Error::Ok)
        return fail("present", e);
      SDL_GL_SwapWindow(window);
      SDL_Event ev;
      bool closed = false;
      while (SDL_PollEvent(&ev)) closed = closed || ev.type == SDL_QUIT;
      if (closed) break;
    }
#endif
    if (frame % long(fps) == 0) {  // once a second of path time
      const triage::RendererStats& s = renderer->stats();
      std::printf("t = %4.1f s, frame %llu: %.2f ms (allocator %.3f ms, max %.3f), Q %.4g, gap bound %.3g\n",
                  double(t), static_cast<unsigned long long>(s.frames), s.frame_ms, s.allocator_ms,
                  s.allocator_ms_max, s.quality, s.gap_bound);
      print_budget(s.texture_pool, 1048576.0, "MiB");
      print_budget(s.upload_per_frame, 1048576.0, "MiB");
      print_budget(s.envmap_slots, 1.0, "slots");
      print_budget(s.elements, 1.0, "elements");
    }
  }
  const triage::RendererStats& s = renderer->stats();
  std::printf("done: %llu frames, %u decisions, %u budget violations\n",
              static_cast<unsigned long long>(s.frames), s.decisions, s.budget_violations);
  const int code = s.budget_violations == 0 ? 0 : 1;
#if TRIAGE_GAME_LOOP_WINDOW
  if (window) {
    renderer.reset();  // its GL objects go while the window's context is current
    SDL_GL_DeleteContext(context);
    SDL_DestroyWindow(window);
    SDL_Quit();
  }
#endif
  return code;
}

// A minimal fixed-budget game loop on Triage's public API (docs/api.md): load a pack, walk
// one of its camera paths at a fixed frame rate, and print every budget's use each second
// of path time. In a window where one can be had (built with SDL2, and a display to open it
// on): the window's GLES 3 context is made current, and every frame the renderer's image is
// presented into the window's framebuffer; headless otherwise (platform::HeadlessGl), or with
// --headless.
//
//   triage-game-loop --pack P [--path NAME] [the shared options: triage/options.h] [--frames N] [--headless]
//                    [--pace]
// --pace: the loop keeps to its 30 frames a second, each frame no earlier than frame/30 s after
// the first, and gives the wait to Renderer::idle(), where the streaming goes on.
// (PACK [PATH] as the first words and --pool-mib are the old spellings, kept one release.)
#if TRIAGE_GAME_LOOP_WINDOW
#include <SDL.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "triage/options.h"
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
  // The options every program that runs the engine shares: one spelling, range and default.
  triage::RuntimeOptions options;
  long max_frames = -1;
  bool headless = false, pace = false;
  for (int i = 1; i < argc; ++i) {
    std::string why, note;
    const triage::OptionParse op = triage::parse_runtime_option(argc, argv, &i, &options, &why, &note);
    if (!note.empty()) std::fprintf(stderr, "triage-game-loop: note: %s\n", note.c_str());
    if (op == triage::OptionParse::Taken) continue;
    if (op == triage::OptionParse::Error) {
      std::fprintf(stderr, "triage-game-loop: error: %s (see triage-game-loop --help)\n", why.c_str());
      return 2;
    }
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::printf(
          "usage: triage-game-loop --pack P [--path NAME] [--frames N] [--headless] [--pace]\n"
          "  walks the path (default: the pack's first) and prints every budget each second\n"
          "  --frames N   stop after N frames (default: the whole path)\n"
          "  --headless   no window, even where there is a display\n"
          "  --pace       30 frames a second, no faster: the wait for each frame's time goes to the\n"
          "               streaming (Renderer::idle)\n%s",
          triage::kRuntimeOptionsHelp);
      return 0;
    } else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) {
      char* end = nullptr;
      max_frames = std::strtol(argv[++i], &end, 10);
      if (*end || max_frames < 1 || max_frames > 100000000) {
        std::fprintf(stderr, "triage-game-loop: error: --frames must be an integer in 1..100000000\n");
        return 2;
      }
    } else if (!std::strcmp(argv[i], "--headless")) {
      headless = true;
    } else if (!std::strcmp(argv[i], "--pace")) {
      pace = true;
    } else if (argv[i][0] != '-' && (options.pack.empty() || options.path.empty())) {
      const bool pack = options.pack.empty();  // the first free of PACK, PATH
      (pack ? options.pack : options.path) = argv[i];
      std::fprintf(stderr, "triage-game-loop: note: a positional %s is deprecated: use %s %s\n",
                   pack ? "PACK" : "PATH", pack ? "--pack" : "--path", argv[i]);
    } else {
      std::fprintf(stderr, "triage-game-loop: error: unknown argument '%s' (see triage-game-loop --help)\n",
                   argv[i]);
      return 2;
    }
  }
  if (options.pack.empty()) {
    std::fprintf(stderr, "triage-game-loop: error: no pack given (--pack P)\n");
    return 2;
  }
  const triage::RendererDesc& desc = options.renderer_desc();
  const char* path_name = options.path.empty() ? nullptr : options.path.c_str();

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
  const auto start = std::chrono::steady_clock::now();
  double idle_ms = 0, wait_ms = 0;  // the texture work in the waits, and the waits (--pace)
  for (long frame = 0; max_frames < 0 || frame < max_frames; ++frame) {
    const float t = float(frame) / fps;
    if (t > duration) break;
    if (pace && frame > 0) {  // the wait for this frame's time: the streaming's, then a sleep
      const auto due = start + std::chrono::duration<double>(double(frame) / double(fps));
      const double left = std::chrono::duration<double>(due - std::chrono::steady_clock::now()).count();
      wait_ms += 1000.0 * std::max(0.0, left);
      if (triage::Error e = renderer->pace(std::max(0.0, left)); e != triage::Error::Ok)
        return fail("idle", e);
      idle_ms += renderer->stats().idle_ms;
    }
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
      std::printf(
          "t = %4.1f s, frame %llu: %.2f ms (texture work %.3f ms, CPU %.3f; allocator %.3f ms, "
          "max %.3f), Q %.4g, gap bound %.3g\n",
          double(t), static_cast<unsigned long long>(s.frames), s.frame_ms, s.manager_ms, s.manager_cpu_ms,
          s.allocator_ms, s.allocator_ms_max, s.quality, s.gap_bound);
      print_budget(s.texture_pool, 1048576.0, "MiB");
      print_budget(s.upload_per_frame, 1048576.0, "MiB");
      print_budget(s.envmap_slots, 1.0, "slots");
      print_budget(s.elements, 1.0, "elements");
    }
  }
  const triage::RendererStats& s = renderer->stats();
  std::printf("done: %llu frames, %u decisions, %u budget violations\n",
              static_cast<unsigned long long>(s.frames), s.decisions, s.budget_violations);
  if (pace)
    std::printf("paced at %.0f frames a second: %.3f ms of texture work in %.1f ms of waits\n", double(fps),
                idle_ms, wait_ms);
  std::printf(
      "texture work over the %.1f ms slice: %u frames by thread CPU time, %u by wall; %llu textures "
      "came into view (the slowest %u frames); %.2f %% of on-screen texture-frames below their "
      "wanted level\n",
      double(desc.engine.allocator_slice_us ? desc.engine.allocator_slice_us
                                            : triage::EngineLimits::kDefaultAllocatorSliceUs) /
          1000.0,
      s.frames_over_slice_cpu, s.frames_over_slice, static_cast<unsigned long long>(s.latency_samples),
      s.latency_max,
      s.visible_texture_frames ? 100.0 * double(s.pop_texture_frames) / double(s.visible_texture_frames)
                               : 0.0);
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

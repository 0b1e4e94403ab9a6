// triage-view: a pack in a window (SDL2, a GLES 3 context through EGL), with a fly camera, the
// pack's paths, live policy and mode switches, a budget HUD and the accuracy and ID views drawn
// by the engine (docs/viewer.md). --frames N --screenshot PATH draws N frames and writes the
// last as PNG (tests, and people without a desktop).
#include <SDL.h>

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "../cli.h"
#include "triage/gpu/hud.h"
#include "triage/options.h"
#include "triage/platform/clock.h"
#include "triage/platform/file.h"
#include "triage/platform/png.h"
#include "triage/renderer.h"

using namespace triage;

namespace {

constexpr const char* kTool = "triage-view";

void print_help() {
  std::printf(
      "usage: triage-view --pack P [the shared options below] [--time T] [--play]\n"
      "                   [--no-hud] [--pace] [--fps F]\n"
      "                   [--frames N --screenshot PATH] [--stats PATH] [--keys LIST]\n"
      "  opens the pack in a window (SDL2: X11, Wayland, or KMSDRM on a board without a desktop);\n"
      "  a triage-run walk can be watched with the same shared options\n"
      "%s"
      "  (--path: the path to start on, default the pack's first, none: the framing view;\n"
      "   --policy gold cannot be switched live)\n"
      "  --time T         at T seconds of the path; --play plays it from there\n"
      "  --frames N       draw N frames, write the last to --screenshot PATH (PNG, with the HUD), exit\n"
      "  --stats PATH     at exit, the last frame's budgets and timings as JSON (what the HUD shows)\n"
      "  --pace           F frames a second, no faster (no vsync): the wait until 1/F s after the\n"
      "                   frame began goes to the streaming (Renderer::idle), then a sleep\n"
      "  --fps F          the rate of --pace and the path time a --frames frame advances, 1/F s\n"
      "                   (1..240, default 30)\n"
      "  --keys LIST      scripted input, injected as SDL key events: F:KEY presses KEY at frame F,\n"
      "                   F:+KEY holds it down from F, F:-KEY lets it go (KEY as SDL names it: V, W,\n"
      "                   Space, Left, ...), e.g. 2:+W,12:-W,14:V\n"
      "keys:\n"
      "  W A S D          fly forward, left, back, right     Q E   down, up\n"
      "  mouse (left button held)  look around                 Shift  4x faster\n"
      "  + -              camera speed x2, /2                 Space  play / pause the path\n"
      "  N                next path (from its start)          Left Right  the path time -/+ 1 s\n"
      "  1 2 3            policy perceptual, screen-size, visible-lru\n"
      "  M                mode frame-rate / steady            V  the next view (--view's five in turn)\n"
      "  PageDown PageUp  the pool the decisions fit in /1.25, x1.25 (up to --texture-pool-mib)\n"
      "  P                pause / resume streaming\n"
      "  H                HUD on / off                         F12  screenshot (triage-view-NNN.png)\n"
      "  Esc              quit\n",
      kRuntimeOptionsHelp);
}

int sdl_fail(const std::string& what) {
  std::fprintf(stderr, "%s: error: %s: %s\n", kTool, what.c_str(), SDL_GetError());
  return 1;
}

double mib(uint64_t b) { return double(b) / 1048576.0; }

// The HUD (docs/viewer.md): one bar per budget with its limit, use and peak, the frame's
// timings, the policy, mode, view and camera; the accuracy view's legend.
struct HudLayout {
  static constexpr float kX = 10, kY = 10, kBarW = 180, kBarH = 10, kRow = 16, kLabelW = 96;
};

// A debug view's legend along the bottom of a framebuffer `h` pixels high: a swatch and a name
// for each of its `n` colours.
void draw_legend(gpu::Hud& hud, float h, const char* const* names, const float (*colours)[3], int n) {
  const float white[4] = {1, 1, 1, 1}, panel[4] = {0, 0, 0, 0.45f};
  float x = HudLayout::kX;
  const float y = h - 24;
  hud.rect(x - 6, y - 6, float(n) * 92 + 8, 24, panel);
  for (int k = 0; k < n; ++k) {
    const float c[4] = {colours[k][0], colours[k][1], colours[k][2], 1};
    hud.rect(x, y, 12, 12, c);
    hud.text(x + 16, y + 1, names[k], white);
    x += 92;
  }
}

void draw_hud(gpu::Hud& hud, const Renderer& r, uint32_t w, uint32_t h, const std::string& where,
              bool paused) {
  const RendererStats& s = r.stats();
  const float white[4] = {1, 1, 1, 1}, grey[4] = {0.8f, 0.8f, 0.8f, 1}, panel[4] = {0, 0, 0, 0.45f};
  const float blue[4] = {0.25f, 0.55f, 0.95f, 0.95f}, amber[4] = {0.95f, 0.65f, 0.15f, 0.95f},
              green[4] = {0.3f, 0.8f, 0.35f, 0.95f};
  using L = HudLayout;
  hud.begin(w, h);
  struct Row {
    const char* label;
    const BudgetStats* b;
    const float* colour;
    bool bytes;
  };
  const Row rows[] = {
      {"texture pool", &s.texture_pool, blue, true},
      {"uploads/frame", &s.upload_per_frame, amber, true},
      {"env-map slots", &s.envmap_slots, green, false},
      {"env-map bytes", &s.envmap_bytes, green, true},
      {"elements", &s.elements, grey, false},
      {"render targets", &s.render_target_bytes, grey, true},
      {"buffers", &s.buffer_bytes, grey, true},
  };
  const float n = float(std::size(rows));
  hud.rect(L::kX - 6, L::kY - 6, L::kLabelW + L::kBarW + 200, (n + 6) * L::kRow + 8, panel);
  float y = L::kY;
  char line[256];
  for (const Row& row : rows) {
    hud.text(L::kX, y, row.label, white);
    hud.bar(L::kX + L::kLabelW, y, L::kBarW, L::kBarH, row.b->used, row.b->peak, row.b->limit, row.colour);
    if (row.bytes)
      std::snprintf(line, sizeof line, "%.1f / %.1f MiB (peak %.1f)", mib(row.b->used), mib(row.b->limit),
                    mib(row.b->peak));
    else
      std::snprintf(
          line, sizeof line, "%llu / %llu (peak %llu)", static_cast<unsigned long long>(row.b->used),
          static_cast<unsigned long long>(row.b->limit), static_cast<unsigned long long>(row.b->peak));
    hud.text(L::kX + L::kLabelW + L::kBarW + 8, y, line, grey);
    y += L::kRow;
  }
  hud.text(L::kX, y, "GPU bytes", white);
  hud.bar(L::kX + L::kLabelW, y, L::kBarW, L::kBarH, s.gpu_bytes, s.gpu_bytes_peak, s.gpu_bytes_limit, blue);
  std::snprintf(line, sizeof line, "%.1f / %.1f MiB (peak %.1f)", mib(s.gpu_bytes), mib(s.gpu_bytes_limit),
                mib(s.gpu_bytes_peak));
  hud.text(L::kX + L::kLabelW + L::kBarW + 8, y, line, grey);
  y += L::kRow;
  std::snprintf(line, sizeof line,
                "frame %.1f ms  manager %.2f ms (CPU %.2f)  allocator %.3f ms  gap bound %.4f", s.frame_ms,
                s.manager_ms, s.manager_cpu_ms, s.allocator_ms, s.gap_bound);
  hud.text(L::kX, y, line, white);
  y += L::kRow;
  std::snprintf(line, sizeof line, "policy %s  mode %s  view %s  Q %.4f  violations %u",
                policy_name(r.policy()), r.mode() == ResidencyMode::Steady ? "steady" : "frame-rate",
                view_name(r.view()), s.quality, s.budget_violations);
  hud.text(L::kX, y, line, white);
  y += L::kRow;
  std::snprintf(line, sizeof line, "decisions fit %.1f MiB of the pool%s", mib(r.texture_pool_target()),
                r.streaming_paused() ? "  STREAMING PAUSED" : "");
  hud.text(L::kX, y, line, white);
  y += L::kRow;
  std::snprintf(line, sizeof line, "%s%s", where.c_str(), paused ? "  (paused)" : "");
  hud.text(L::kX, y, line, grey);
  if (r.view() == RendererView::EnvMaps) {
    const char* names[3] = {"own map", "fallback", "no map"};
    draw_legend(hud, float(h), names, kEnvMapViewColours, 3);
  }
  if (r.view() == RendererView::Accuracy) {
    const char* names[5] = {"2+ short", "1 short", "exact", "1 extra", "2+ extra"};
    draw_legend(hud, float(h), names, kAccuracyViewColours, 5);
  }
}

nlohmann::json budget_json(const BudgetStats& b) {
  return {{"limit", b.limit}, {"used", b.used}, {"peak", b.peak}};
}

// One scripted key event (--keys).
struct ScriptedKey {
  uint32_t frame = 0;
  SDL_Keycode key = SDLK_UNKNOWN;
  bool down = true, up = true;  // a press is both
};

struct Args {
  RuntimeOptions rt;  // the options every program that runs the engine shares (triage/options.h)
  std::string pack, path_name, screenshot, stats;
  std::vector<ScriptedKey> keys;
  uint32_t width = 1024, height = 768, frames = 0;
  double time = -1;
  double fps = 30;  // --fps: --pace's rate, and --frames' path time per frame
  bool play = false, hud = true, pace = false;
};

int parse(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : ""; };
    uint64_t n = 0;
    std::string why;
    if (const OptionParse op = parse_runtime_option(argc, argv, &i, &a.rt, &why); op == OptionParse::Taken) {
      continue;
    } else if (op == OptionParse::Error) {
      return cli::usage_error(kTool, why);
    }
    if (s == "--help" || s == "-h") {
      print_help();
      return -1;
    } else if (s == "--time") {
      if (!cli::parse_number(value(), 0, 1e6, &a.time))
        return cli::usage_error(kTool, "--time must be seconds >= 0");
    } else if (s == "--play") {
      a.play = true;
    } else if (s == "--no-hud") {
      a.hud = false;
    } else if (s == "--pace") {
      a.pace = true;
    } else if (s == "--fps") {
      if (!cli::parse_number(value(), 1, 240, &a.fps))
        return cli::usage_error(kTool, "--fps must be in 1..240");
    } else if (s == "--frames") {
      if (!cli::parse_u64(value(), &n) || n == 0 || n > 1000000)
        return cli::usage_error(kTool, "--frames must be in 1..1000000");
      a.frames = uint32_t(n);
    } else if (s == "--screenshot") {
      a.screenshot = value();
      if (a.screenshot.empty()) return cli::usage_error(kTool, "--screenshot needs a file name");
    } else if (s == "--stats") {
      a.stats = value();
      if (a.stats.empty()) return cli::usage_error(kTool, "--stats needs a file name");
    } else if (s == "--keys") {
      const std::string list = value();
      size_t at = 0;
      while (at < list.size()) {
        const size_t comma = std::min(list.find(',', at), list.size());
        const std::string item = list.substr(at, comma - at);
        const size_t colon = item.find(':');
        ScriptedKey k;
        uint64_t f = 0;
        std::string name = colon == std::string::npos ? "" : item.substr(colon + 1);
        if (!name.empty() && (name[0] == '+' || name[0] == '-')) {
          k.down = name[0] == '+';
          k.up = !k.down;
          name = name.substr(1);
        }
        if (colon == std::string::npos || !cli::parse_u64(item.substr(0, colon).c_str(), &f) || f > 1000000 ||
            (k.key = SDL_GetKeyFromName(name.c_str())) == SDLK_UNKNOWN)
          return cli::usage_error(kTool, "--keys: '" + item + "' is not FRAME:KEY, FRAME:+KEY or FRAME:-KEY");
        k.frame = uint32_t(f);
        a.keys.push_back(k);
        at = comma + 1;
      }
    } else if (!s.empty() && s[0] != '-' && a.rt.pack.empty()) {
      // The old spelling, kept one release.
      std::fprintf(stderr, "%s: note: a positional PACK is deprecated: use --pack %s\n", kTool, s.c_str());
      a.rt.pack = s;
    } else {
      return cli::usage_error(kTool, "unknown argument '" + s + "'");
    }
  }
  if (a.rt.pack.empty()) return cli::usage_error(kTool, "no pack given (--pack P)");
  a.pack = a.rt.pack;
  a.path_name = a.rt.path;
  a.width = a.rt.desc.width;
  a.height = a.rt.desc.height;
  if (!a.screenshot.empty() && a.frames == 0) return cli::usage_error(kTool, "--screenshot needs --frames N");
  // The outputs checked before the window opens and the frames run.
  for (const std::string* o : {&a.screenshot, &a.stats}) {
    std::string why;
    if (!o->empty() && !cli::writable(*o, false, &why))
      return cli::fail(kTool, *o, Error::FileWriteFailed, why);
  }
  return 0;
}

// The default framebuffer's pixels, top row first.
bool read_window(uint32_t w, uint32_t h, std::vector<uint8_t>& rgba) {
  rgba.resize(size_t(w) * h * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, GLsizei(w), GLsizei(h), GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  if (glGetError() != GL_NO_ERROR) return false;
  const size_t row = size_t(w) * 4;
  for (uint32_t y = 0; y < h / 2; ++y)
    std::swap_ranges(rgba.begin() + long(y * row), rgba.begin() + long((y + 1) * row),
                     rgba.begin() + long((h - 1 - y) * row));
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (int rc = parse(argc, argv, a)) return rc < 0 ? 0 : rc;

  // A GLES 3 context through EGL, in the display the environment names.
  SDL_SetHint(SDL_HINT_VIDEO_X11_FORCE_EGL, "1");
  if (SDL_Init(SDL_INIT_VIDEO) != 0) return sdl_fail("no display (SDL video)");
  // SDL falls back to drivers that show nothing; unless asked for by name, that is no display.
  const char* driver = SDL_GetCurrentVideoDriver();
  if (!std::getenv("SDL_VIDEODRIVER") && driver &&
      (!std::strcmp(driver, "offscreen") || !std::strcmp(driver, "dummy"))) {
    std::fprintf(
        stderr,
        "%s: error: no display (SDL video): only SDL's '%s' driver, which shows nothing; set DISPLAY or "
        "WAYLAND_DISPLAY, or run on a KMSDRM console (SDL_VIDEODRIVER=%s to render there anyway)\n",
        kTool, driver, driver);
    SDL_Quit();
    return 1;
  }
  SDL_GL_SetAttribute(SDL_GL_CONTEXT_PROFILE_MASK, SDL_GL_CONTEXT_PROFILE_ES);
  SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
  SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 0);
  SDL_GL_SetAttribute(SDL_GL_DEPTH_SIZE, 24);
  SDL_GL_SetAttribute(SDL_GL_FRAMEBUFFER_SRGB_CAPABLE, 1);
  SDL_Window* window =
      SDL_CreateWindow(("triage-view: " + a.pack).c_str(), SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED,
                       int(a.width), int(a.height), SDL_WINDOW_OPENGL);
  if (!window) {
    SDL_Quit();
    return sdl_fail("cannot open a window");
  }
  SDL_GLContext context = SDL_GL_CreateContext(window);
  if (!context) {
    SDL_DestroyWindow(window);
    SDL_Quit();
    return sdl_fail("cannot make a GLES 3 context");
  }
  SDL_GL_SetSwapInterval(a.frames || a.pace ? 0 : 1);  // (--pace keeps the rate itself)
  int code = 0;
  {
    const RendererDesc& desc = a.rt.renderer_desc();
    std::unique_ptr<Renderer> r;
    char detail[512] = {0};
    gpu::Hud hud;
    if (Error ce = Renderer::create(desc, &r, detail, sizeof detail); ce != Error::Ok) {
      code = cli::fail(kTool, a.pack, ce, detail);
    } else if (Error he = hud.init(); he != Error::Ok) {
      code = cli::fail(kTool, "HUD", he);
    } else {
      // The camera: a path (its pose at the path time), or the framing view; the fly camera
      // takes over from wherever it is when a movement key or the mouse moves it.
      int32_t path = -1;
      if (!a.path_name.empty()) {
        path = r->find_path(a.path_name.c_str());
        if (path < 0)
          code =
              cli::fail(kTool, a.pack, Error::InvalidArgument, "no camera path named '" + a.path_name + "'");
      } else if (r->path_count() > 0) {
        path = 0;
      }
      float t = a.time >= 0 ? float(a.time) : 0.0f;
      bool playing = a.play, on_path = path >= 0, show_hud = a.hud, quit = code != 0;
      CameraPose pose = r->framing_pose();
      if (on_path) (void)r->path_pose(uint32_t(path), t, &pose);
      glm::vec3 dir = glm::normalize(pose.look_at - pose.position);
      float speed = 0.15f * std::max(r->scene_size(), 1e-3f);  // units a second
      uint32_t frame = 0, shots = 0;
      uint64_t last = platform::monotonic_ns();
      // --pace: each frame shown no earlier than 1/F s after the previous one began (a frame
      // late by more does not make the next ones short); the wait is the streaming's
      // (Renderer::idle), then a sleep for what it leaves.
      const uint64_t paced_period_ns = uint64_t(1e9 / a.fps);
      double idle_ms_total = 0, wait_ms_total = 0;
      std::vector<uint8_t> pixels;
      // Keys held down, from the events (the window's and --keys' alike).
      bool held[SDL_NUM_SCANCODES] = {};
      while (!quit) {
        const uint64_t now = platform::monotonic_ns();
        const float dt = a.frames ? float(1.0 / a.fps) : std::min(0.1f, float(double(now - last) / 1e9));
        last = now;
        for (const ScriptedKey& k : a.keys) {
          if (k.frame != frame) continue;
          for (int phase = 0; phase < 2; ++phase) {
            if ((phase == 0 && !k.down) || (phase == 1 && !k.up)) continue;
            SDL_Event e{};
            e.type = phase == 0 ? SDL_KEYDOWN : SDL_KEYUP;
            e.key.state = phase == 0 ? SDL_PRESSED : SDL_RELEASED;
            e.key.keysym.sym = k.key;
            e.key.keysym.scancode = SDL_GetScancodeFromKey(k.key);
            e.key.windowID = SDL_GetWindowID(window);
            SDL_PushEvent(&e);
          }
        }
        SDL_Event ev;
        bool screenshot = false;
        while (SDL_PollEvent(&ev)) {
          if (ev.type == SDL_KEYDOWN || ev.type == SDL_KEYUP)
            held[ev.key.keysym.scancode] = ev.type == SDL_KEYDOWN;
          if (ev.type == SDL_QUIT) quit = true;
          if (ev.type == SDL_MOUSEMOTION && (ev.motion.state & SDL_BUTTON_LMASK)) {
            on_path = false;
            const float yaw = -0.004f * float(ev.motion.xrel), pitch = -0.004f * float(ev.motion.yrel);
            const glm::vec3 right = glm::normalize(glm::cross(dir, glm::vec3(0, 1, 0)));
            dir = glm::normalize(dir + yaw * right + pitch * glm::vec3(0, 1, 0));
            dir.y = std::clamp(dir.y, -0.98f, 0.98f);
            dir = glm::normalize(dir);
          }
          if (ev.type != SDL_KEYDOWN || ev.key.repeat) continue;
          const SDL_Keycode k = ev.key.keysym.sym;
          if (k == SDLK_ESCAPE) quit = true;
          if (k == SDLK_SPACE && path >= 0) {
            playing = !playing;
            on_path = true;
          }
          if ((k == SDLK_LEFT || k == SDLK_RIGHT) && path >= 0) {
            t = std::clamp(t + (k == SDLK_LEFT ? -1.0f : 1.0f), 0.0f, r->path_duration(uint32_t(path)));
            on_path = true;
          }
          if (k == SDLK_n && r->path_count() > 0) {
            path = int32_t((uint32_t(path + 1)) % r->path_count());
            t = 0;
            on_path = true;
          }
          if (k == SDLK_PLUS || k == SDLK_EQUALS || k == SDLK_KP_PLUS) speed *= 2.0f;
          if (k == SDLK_MINUS || k == SDLK_KP_MINUS) speed *= 0.5f;
          const TexturePolicy live[3] = {TexturePolicy::Perceptual, TexturePolicy::ScreenSize,
                                         TexturePolicy::VisibleLru};
          if (k >= SDLK_1 && k <= SDLK_3) {
            if (Error e = r->set_policy(live[k - SDLK_1]); e != Error::Ok)
              std::fprintf(stderr, "%s: policy: %s (gold is chosen at start)\n", kTool, error_message(e));
          }
          if (k == SDLK_m)
            (void)r->set_mode(r->mode() == ResidencyMode::Steady ? ResidencyMode::FrameRate
                                                                 : ResidencyMode::Steady);
          if (k == SDLK_v)
            r->set_view(r->view() == RendererView::Shaded     ? RendererView::Accuracy
                        : r->view() == RendererView::Accuracy ? RendererView::Ids
                        : r->view() == RendererView::Ids      ? RendererView::EnvMaps
                        : r->view() == RendererView::EnvMaps  ? RendererView::Mip
                                                              : RendererView::Shaded);
          if (k == SDLK_h) show_hud = !show_hud;
          if (k == SDLK_PAGEDOWN || k == SDLK_PAGEUP) {
            const double f = k == SDLK_PAGEUP ? 1.25 : 0.8;
            const uint64_t limit = r->stats().texture_pool.limit;
            const uint64_t next =
                std::clamp<uint64_t>(uint64_t(double(r->texture_pool_target()) * f), limit / 256, limit);
            (void)r->set_texture_pool_target(std::max<uint64_t>(next, 1));
          }
          if (k == SDLK_p) r->set_streaming_paused(!r->streaming_paused());
          if (k == SDLK_F12) screenshot = true;
        }
        // The fly camera (held keys).
        const bool* keys = held;
        const glm::vec3 right = glm::normalize(glm::cross(dir, glm::vec3(0, 1, 0)));
        glm::vec3 move(0.0f);
        if (keys[SDL_SCANCODE_W]) move += dir;
        if (keys[SDL_SCANCODE_S]) move -= dir;
        if (keys[SDL_SCANCODE_D]) move += right;
        if (keys[SDL_SCANCODE_A]) move -= right;
        if (keys[SDL_SCANCODE_E]) move += glm::vec3(0, 1, 0);
        if (keys[SDL_SCANCODE_Q]) move -= glm::vec3(0, 1, 0);
        if (glm::length(move) > 0) {
          on_path = false;
          const float boost = (keys[SDL_SCANCODE_LSHIFT] || keys[SDL_SCANCODE_RSHIFT]) ? 4.0f : 1.0f;
          pose.position += glm::normalize(move) * speed * boost * dt;
        }
        if (on_path && path >= 0) {
          if (playing) {
            t += dt;
            if (t > r->path_duration(uint32_t(path))) t = 0;
          }
          (void)r->path_pose(uint32_t(path), t, &pose);
          dir = glm::normalize(pose.look_at - pose.position);
        }
        pose.look_at = pose.position + dir;
        if (Error e = r->set_camera(pose); e != Error::Ok) {
          code = cli::fail(kTool, "camera", e);
          break;
        }
        if (Error e = r->draw(); e != Error::Ok) {
          code = cli::fail(kTool, "draw", e);
          break;
        }
        int dw = 0, dh = 0;
        SDL_GL_GetDrawableSize(window, &dw, &dh);
        if (Error e = r->present(0, uint32_t(dw), uint32_t(dh)); e != Error::Ok) {
          code = cli::fail(kTool, "present", e);
          break;
        }
        if (show_hud) {
          char where[160];
          if (on_path && path >= 0)
            std::snprintf(where, sizeof where, "path %s  t %.2f / %.2f s", r->path_name(uint32_t(path)),
                          double(t), double(r->path_duration(uint32_t(path))));
          else
            std::snprintf(where, sizeof where, "fly camera at (%.2f, %.2f, %.2f), speed %.2f/s",
                          double(pose.position.x), double(pose.position.y), double(pose.position.z),
                          double(speed));
          draw_hud(hud, *r, uint32_t(dw), uint32_t(dh), where, !playing && on_path && path >= 0);
          if (Error e = hud.end(); e != Error::Ok) {
            code = cli::fail(kTool, "HUD", e);
            break;
          }
        }
        ++frame;
        const bool last_frame = a.frames && frame >= a.frames;
        if (screenshot || (last_frame && !a.screenshot.empty())) {
          const std::string file = last_frame && !a.screenshot.empty()
                                       ? a.screenshot
                                       : "triage-view-" + std::to_string(shots++) + ".png";
          std::string d;
          if (!read_window(uint32_t(dw), uint32_t(dh), pixels)) {
            code = cli::fail(kTool, "screenshot", Error::GlError, "glReadPixels of the window");
            break;
          }
          if (Error e = platform::write_png(file, dw, dh, 4, pixels.data(), &d); e != Error::Ok) {
            code = cli::fail(kTool, file, e, d);
            break;
          }
          std::printf("wrote %s (%dx%d, frame %u)\n", file.c_str(), dw, dh, frame);
        }
        if (a.pace) {
          const uint64_t due = now + paced_period_ns;
          const uint64_t w0 = platform::monotonic_ns();
          if (due > w0) {
            if (Error e = r->pace(double(due - w0) / 1e9); e != Error::Ok) {
              code = cli::fail(kTool, "idle", e);
              break;
            }
            idle_ms_total += r->stats().idle_ms;
            wait_ms_total += double(platform::monotonic_ns() - w0) / 1e6;
          }
        }
        SDL_GL_SwapWindow(window);
        if (last_frame) break;
      }
      if (code == 0 && !a.stats.empty()) {
        const RendererStats& s = r->stats();
        const nlohmann::json j = {
            {"frames", s.frames},
            {"policy", policy_name(r->policy())},
            {"view", view_name(r->view())},
            {"texture_pool", budget_json(s.texture_pool)},
            {"upload_per_frame", budget_json(s.upload_per_frame)},
            {"envmap_slots", budget_json(s.envmap_slots)},
            {"envmap_bytes", budget_json(s.envmap_bytes)},
            {"elements", budget_json(s.elements)},
            {"render_target_bytes", budget_json(s.render_target_bytes)},
            {"buffer_bytes", budget_json(s.buffer_bytes)},
            {"gpu_bytes", {{"limit", s.gpu_bytes_limit}, {"used", s.gpu_bytes}, {"peak", s.gpu_bytes_peak}}},
            {"camera", {pose.position.x, pose.position.y, pose.position.z}},
            {"on_path", on_path},
            {"path_time", t},
            {"texture_pool_target", r->texture_pool_target()},
            {"streaming_paused", r->streaming_paused()},
            {"uploaded_bytes", s.uploaded_bytes},
            {"frame_ms", s.frame_ms},
            {"manager_ms", s.manager_ms},
            {"manager_cpu_ms", s.manager_cpu_ms},
            {"frames_over_slice", s.frames_over_slice},
            {"frames_over_slice_cpu", s.frames_over_slice_cpu},
            {"latency_samples", s.latency_samples},
            {"latency_frames_max", s.latency_max},
            {"visible_texture_frames", s.visible_texture_frames},
            {"pop_texture_frames", s.pop_texture_frames},
            {"gap_bound", s.gap_bound},
            {"budget_violations", s.budget_violations},
            {"paced", a.pace},
            {"idle_ms_total", idle_ms_total},  // --pace: the texture work in the waits
            {"wait_ms_total", wait_ms_total},  // and the waits
            {"waits_late", s.waits_late}};
        const std::string text = j.dump(2) + "\n";
        std::string d;
        if (Error e = platform::write_file_atomic(a.stats, text.data(), text.size(), &d); e != Error::Ok)
          code = cli::fail(kTool, a.stats, e, d);
      }
    }
    hud.release();
  }
  SDL_GL_DeleteContext(context);
  SDL_DestroyWindow(window);
  SDL_Quit();
  return code;
}

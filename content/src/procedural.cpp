#include "triage/content/procedural.h"

#include <algorithm>
#include <cmath>

#include "triage/color.h"

namespace triage::content {

namespace {

constexpr float kPi = 3.14159265358979f;

// Integer hash (splitmix64-style) -> [0, 1).
uint64_t mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
float hash01(uint64_t seed, int64_t x, int64_t y) {
  const uint64_t h = mix(seed ^ mix(uint64_t(x) * 0x632be59bd9b4e019ull ^ mix(uint64_t(y))));
  return float(h >> 40) / float(1ull << 24);
}

// Periodic value noise (period in lattice cells) so textures tile seamlessly.
float value_noise(uint64_t seed, float x, float y, int period) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = int64_t(fx), iy = int64_t(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  // The lattice wraps with the period: a coordinate within a period of [0, p) without a
  // division (the texture's own u, v are), else by the remainder (the same value either way).
  const int64_t p = period;
  auto wrap = [p](int64_t a) {
    return a >= 0 && a < p ? a : a >= p && a < 2 * p ? a - p : ((a % p) + p) % p;
  };
  // hash01(seed, x, y) with y's mix shared by the two corners of a row.
  auto h = [seed](int64_t lx, uint64_t my) {
    const uint64_t v = mix(seed ^ mix(uint64_t(lx) * 0x632be59bd9b4e019ull ^ my));
    return float(v >> 40) / float(1ull << 24);
  };
  const int64_t x0 = wrap(ix), x1 = wrap(ix + 1);
  const uint64_t m0 = mix(uint64_t(wrap(iy))), m1 = mix(uint64_t(wrap(iy + 1)));
  const float a = h(x0, m0), b = h(x1, m0), c = h(x0, m1), d = h(x1, m1);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

// Fractal sum over octaves, result roughly in [0, 1]. u, v in [0, 1) of the texture.
float fbm(uint64_t seed, float u, float v, int base_period, int octaves, float gain = 0.5f) {
  float sum = 0, amp = 1, norm = 0;
  int period = base_period;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * value_noise(seed + uint64_t(o) * 7919u, u * float(period), v * float(period), period);
    norm += amp;
    amp *= gain;
    period *= 2;
  }
  return sum / norm;
}

struct Rgb {
  float r, g, b;
};
// Palette colours given as sRGB (as an artist picks them), converted to linear.
Rgb srgb(float r, float g, float b) { return {srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b)}; }
Rgb lerp(Rgb a, Rgb b, float t) {
  return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}
Rgb scale(Rgb a, float s) { return {a.r * s, a.g * s, a.b * s}; }
float clamp01(float v) { return std::min(1.0f, std::max(0.0f, v)); }
float smoothstep(float e0, float e1, float x) {
  const float t = clamp01((x - e0) / (e1 - e0));
  return t * t * (3 - 2 * t);
}
// Seeded hue shift within a kind: a small rotation of the palette.
Rgb vary(Rgb c, uint64_t seed, float amount) {
  const float k = (hash01(seed, 11, 13) - 0.5f) * 2 * amount;
  const float j = (hash01(seed, 17, 19) - 0.5f) * 2 * amount;
  return {clamp01(c.r * (1 + k)), clamp01(c.g * (1 + j)), clamp01(c.b * (1 - k))};
}

using Shader = Rgb (*)(uint64_t seed, float u, float v, uint32_t size);

Rgb tiles(uint64_t seed, float u, float v, uint32_t) {
  const int n = 8;  // tiles per side
  const float x = u * n, y = v * n;
  const int64_t tx = int64_t(std::floor(x)), ty = int64_t(std::floor(y));
  const float fx = x - float(tx), fy = y - float(ty);
  const float grout = 0.045f;
  const float edge = std::min(std::min(fx, 1 - fx), std::min(fy, 1 - fy));
  const Rgb a = vary(srgb(0.93f, 0.90f, 0.82f), seed, 0.08f);
  const Rgb b = vary(srgb(0.62f, 0.25f, 0.16f), seed + 1, 0.1f);
  Rgb tile = ((tx + ty) & 1) ? a : b;
  tile = scale(tile, 0.95f + 0.1f * hash01(seed, tx, ty) + 0.015f * (fbm(seed, u, v, 16, 3) - 0.5f));
  const Rgb g = srgb(0.30f, 0.29f, 0.27f);
  return lerp(g, tile, smoothstep(grout * 0.5f, grout, edge));
}

Rgb marble(uint64_t seed, float u, float v, uint32_t) {
  const float turb = fbm(seed, u, v, 4, 6);
  const float t = std::sin((u * 3 + v * 2) * 2 * kPi + turb * 9.0f);
  const float vein = std::pow(1 - std::fabs(t), 10.0f);
  const Rgb base = vary(srgb(0.90f, 0.89f, 0.86f), seed, 0.04f);
  const Rgb cloud = srgb(0.80f, 0.80f, 0.78f);
  const Rgb veinc = vary(srgb(0.45f, 0.44f, 0.45f), seed + 3, 0.05f);
  const Rgb c = lerp(base, cloud, fbm(seed + 5, u, v, 8, 4));
  return lerp(c, veinc, 0.6f * vein);
}

// Wood grain: rings along one axis, perturbed.
Rgb wood_grain(uint64_t seed, float along, float across, Rgb light, Rgb dark, float ring_freq,
               float contrast) {
  const float n = fbm(seed, along * 0.25f, across, 4, 4);
  const float rings = 0.5f + 0.5f * std::sin((across * ring_freq + n * 3.0f) * 2 * kPi);
  const float streak = fbm(seed + 9, along * 0.1f, across * 4, 16, 3);
  return lerp(light, dark, contrast * (0.65f * rings + 0.35f * streak));
}

Rgb wood_tiles(uint64_t seed, float u, float v, uint32_t) {
  const int blocks = 4;  // basket weave: blocks of 3 planks, alternating direction
  const float x = u * blocks, y = v * blocks;
  const int64_t bx = int64_t(std::floor(x)), by = int64_t(std::floor(y));
  float fx = x - float(bx), fy = y - float(by);
  const bool turned = ((bx + by) & 1) != 0;
  if (turned) std::swap(fx, fy);
  const float plank = fy * 3;
  const int64_t pi = int64_t(std::floor(plank));
  const float fp = plank - float(pi);
  const uint64_t ps = seed + uint64_t(bx * 31 + by * 17 + pi * 7);
  const Rgb light = vary(srgb(0.76f, 0.55f, 0.33f), ps, 0.12f);
  const Rgb dark = vary(srgb(0.45f, 0.28f, 0.14f), ps + 1, 0.1f);
  Rgb c = wood_grain(ps, fx, fp * 0.33f + hash01(ps, 1, 1), light, dark, 6.0f, 0.8f);
  const float seam = std::min(std::min(fp, 1 - fp) * 3, std::min(fx, 1 - fx));
  return scale(c, 0.55f + 0.45f * smoothstep(0.0f, 0.02f, seam));
}

Rgb plain_wood(uint64_t seed, float u, float v, uint32_t) {
  const Rgb light = vary(srgb(0.86f, 0.74f, 0.58f), seed, 0.05f);
  const Rgb dark = srgb(0.80f, 0.67f, 0.50f);
  return wood_grain(seed, u, v, light, dark, 3.0f, 0.55f);
}

Rgb wallpaper(uint64_t seed, float u, float v, uint32_t) {
  const int n = 6;
  const float x = u * n, y = v * n;
  const float fx = x - std::floor(x) - 0.5f, fy = y - std::floor(y) - 0.5f;
  const float r = std::sqrt(fx * fx + fy * fy), a = std::atan2(fy, fx);
  const float petal = 0.28f + 0.1f * std::cos(6 * a);
  const float motif = 1 - smoothstep(petal - 0.02f, petal + 0.02f, r);
  const float stripe = 0.5f + 0.5f * std::cos(u * 2 * kPi * 24);
  const Rgb ground = vary(srgb(0.70f, 0.72f, 0.58f), seed, 0.15f);
  const Rgb ink = vary(srgb(0.38f, 0.45f, 0.30f), seed + 1, 0.15f);
  Rgb c = lerp(ground, scale(ground, 0.92f), stripe * 0.5f);
  c = lerp(c, ink, motif * 0.85f);
  return scale(c, 0.96f + 0.08f * fbm(seed, u, v, 32, 2));
}

Rgb carpet(uint64_t seed, float u, float v, uint32_t size) {
  const float fibre = hash01(seed, int64_t(u * float(size)), int64_t(v * float(size)));
  const float pat = std::fabs(std::sin(u * 2 * kPi * 4) * std::sin(v * 2 * kPi * 4));
  const Rgb a = vary(srgb(0.55f, 0.12f, 0.12f), seed, 0.15f);
  const Rgb b = vary(srgb(0.80f, 0.65f, 0.35f), seed + 1, 0.1f);
  Rgb c = lerp(a, b, smoothstep(0.45f, 0.55f, pat));
  return scale(c, 0.7f + 0.5f * fibre * (0.6f + 0.4f * fbm(seed, u, v, 64, 2)));
}

Rgb brick(uint64_t seed, float u, float v, uint32_t) {
  const int rows = 16, cols = 8;
  const float y = v * rows;
  const int64_t row = int64_t(std::floor(y));
  const float x = u * cols + ((row & 1) ? 0.5f : 0.0f);
  const int64_t col = int64_t(std::floor(x));
  const float fx = x - float(col), fy = y - float(row);
  const float mortar = std::min(std::min(fx, 1 - fx) * 0.5f, std::min(fy, 1 - fy));
  const Rgb base = vary(srgb(0.62f, 0.30f, 0.22f), seed + uint64_t(row * 131 + col), 0.15f);
  const Rgb b = scale(base, 0.8f + 0.3f * fbm(seed, u, v, 32, 4));
  return lerp(srgb(0.70f, 0.68f, 0.62f), b, smoothstep(0.02f, 0.05f, mortar));
}

Rgb fabric(uint64_t seed, float u, float v, uint32_t size) {
  const float threads = float(size) / 4.0f;  // one thread every 4 texels
  const float x = u * threads, y = v * threads;
  const bool over = ((int64_t(std::floor(x)) + int64_t(std::floor(y))) & 1) != 0;
  const float fx = x - std::floor(x), fy = y - std::floor(y);
  const float shade = over ? std::sin(fx * kPi) : std::sin(fy * kPi);
  const Rgb warp = vary(srgb(0.30f, 0.35f, 0.55f), seed, 0.2f);
  const Rgb weft = vary(srgb(0.42f, 0.47f, 0.66f), seed + 1, 0.2f);
  return scale(over ? warp : weft, 0.65f + 0.35f * shade + 0.1f * (fbm(seed, u, v, 8, 2) - 0.5f));
}

Rgb painting(uint64_t seed, float u, float v, uint32_t size) {
  // Frame.
  const float border = std::min(std::min(u, 1 - u), std::min(v, 1 - v));
  if (border < 0.05f) {
    const float bevel = 0.6f + 0.4f * std::sin(border / 0.05f * kPi);
    return scale(srgb(0.72f, 0.55f, 0.20f), bevel);
  }
  // Sky, hills, a lake and trees; brush texture over everything.
  const float hill = 0.55f + 0.12f * fbm(seed, u, 0.0f, 4, 5) - 0.1f * std::sin(u * kPi);
  Rgb c;
  if (v < hill) {
    c = lerp(srgb(0.35f, 0.55f, 0.85f), srgb(0.95f, 0.80f, 0.60f), v / hill);
    const float cloud = smoothstep(0.55f, 0.75f, fbm(seed + 2, u * 2, v * 3, 4, 5));
    c = lerp(c, srgb(0.97f, 0.96f, 0.94f), cloud * 0.8f);
  } else if (v < 0.8f) {
    c = lerp(srgb(0.25f, 0.45f, 0.18f), srgb(0.45f, 0.55f, 0.22f), fbm(seed + 3, u, v, 16, 5));
    const float tree = fbm(seed + 4, u * 3, v * 3, 8, 4);
    if (tree > 0.62f) c = srgb(0.10f, 0.22f, 0.08f);
  } else {
    const float ripple = 0.5f + 0.5f * std::sin(v * float(size) * 0.8f + fbm(seed, u, v, 16, 3) * 10);
    c = lerp(srgb(0.15f, 0.30f, 0.50f), srgb(0.55f, 0.70f, 0.85f), ripple * 0.6f);
  }
  // Figures: small bright strokes.
  for (int k = 0; k < 12; ++k) {
    const float cx = 0.1f + 0.8f * hash01(seed, k, 1), cy = 0.62f + 0.15f * hash01(seed, k, 2);
    const float dx = (u - cx) * 60, dy = (v - cy) * 25;
    if (dx * dx + dy * dy < 1.0f)
      c = srgb(hash01(seed, k, 3), hash01(seed, k, 4) * 0.5f, hash01(seed, k, 5) * 0.4f);
  }
  const float brush = fbm(seed + 7, u * 4, v, 64, 3);
  return scale(c, 0.85f + 0.3f * brush);
}

Shader shader_for(TextureKind k) {
  switch (k) {
    case TextureKind::Tiles: return &tiles;
    case TextureKind::Marble: return &marble;
    case TextureKind::WoodTiles: return &wood_tiles;
    case TextureKind::PlainWood: return &plain_wood;
    case TextureKind::Wallpaper: return &wallpaper;
    case TextureKind::Carpet: return &carpet;
    case TextureKind::Brick: return &brick;
    case TextureKind::Fabric: return &fabric;
    case TextureKind::Painting: return &painting;
  }
  return &tiles;
}

}  // namespace

const char* texture_kind_name(TextureKind kind) {
  switch (kind) {
    case TextureKind::Tiles: return "tiles";
    case TextureKind::Marble: return "marble";
    case TextureKind::WoodTiles: return "wood_tiles";
    case TextureKind::PlainWood: return "plain_wood";
    case TextureKind::Wallpaper: return "wallpaper";
    case TextureKind::Carpet: return "carpet";
    case TextureKind::Brick: return "brick";
    case TextureKind::Fabric: return "fabric";
    case TextureKind::Painting: return "painting";
  }
  return "unknown";
}

std::optional<TextureKind> texture_kind_from_name(std::string_view name) {
  for (TextureKind k : kAllTextureKinds)
    if (name == texture_kind_name(k)) return k;
  return std::nullopt;
}

ImageF make_texture(TextureKind kind, uint32_t size, uint64_t seed) {
  ImageF img(size, size);
  const Shader shade = shader_for(kind);
  // Shade at texel centres; 2x2 supersampling keeps procedural edges from aliasing.
  for (uint32_t y = 0; y < size; ++y) {
    for (uint32_t x = 0; x < size; ++x) {
      Rgb acc{0, 0, 0};
      for (int s = 0; s < 4; ++s) {
        const float u = (float(x) + 0.25f + 0.5f * float(s & 1)) / float(size);
        const float v = (float(y) + 0.25f + 0.5f * float(s >> 1)) / float(size);
        const Rgb c = shade(seed, u, v, size);
        acc = {acc.r + c.r, acc.g + c.g, acc.b + c.b};
      }
      float* t = img.at(x, y);
      t[0] = clamp01(acc.r * 0.25f);
      t[1] = clamp01(acc.g * 0.25f);
      t[2] = clamp01(acc.b * 0.25f);
      t[3] = 1.0f;
    }
  }
  return img;
}

namespace {
uint64_t splitmix(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
double uniform01(uint64_t& state) { return double(splitmix(state) >> 11) * (1.0 / 9007199254740992.0); }

// A zero-mean field of sinusoids with a 1 / f^beta power spectrum, unit standard deviation.
std::vector<float> spectrum_field(uint32_t size, float beta, uint64_t seed) {
  struct Wave {
    int fx, fy;
    float amplitude, phase;
  };
  std::vector<Wave> waves;
  uint64_t rng = seed * 0x2545F4914F6CDD1Dull + 1;
  constexpr int kPerOctave = 24;
  double power = 0;
  for (uint32_t f0 = 1; f0 < size / 2; f0 *= 2) {
    // The octave [f0, 2 f0) holds ∝ f^-beta · f df of the power, ∝ f0^(2 - beta); split evenly.
    const double octave_power = std::pow(double(f0), 2.0 - double(beta));
    for (int k = 0; k < kPerOctave; ++k) {
      const double r = double(f0) * (1.0 + uniform01(rng)), a = 2.0 * 3.14159265358979 * uniform01(rng);
      Wave w;
      w.fx = int(std::lround(r * std::cos(a)));
      w.fy = int(std::lround(r * std::sin(a)));
      if (w.fx == 0 && w.fy == 0) w.fx = 1;
      w.amplitude = float(std::sqrt(2.0 * octave_power / kPerOctave));
      w.phase = float(2.0 * 3.14159265358979 * uniform01(rng));
      power += 0.5 * double(w.amplitude) * w.amplitude;
      waves.push_back(w);
    }
  }
  const float norm = float(1.0 / std::sqrt(std::max(power, 1e-30)));
  std::vector<float> field(size_t(size) * size, 0.0f);
  std::vector<float> row(size);
  const float step = float(2.0 * 3.14159265358979 / double(size));
  for (const Wave& w : waves) {
    const float a = w.amplitude * norm;
    for (uint32_t y = 0; y < size; ++y) {
      const float py = step * float(int64_t(w.fy) * y % int64_t(size)) + w.phase;
      float* out = &field[size_t(y) * size];
      for (uint32_t x = 0; x < size; ++x)
        out[x] += a * std::sin(py + step * float(int64_t(w.fx) * x % int64_t(size)));
    }
  }
  return field;
}
}  // namespace

ImageF make_spectrum_texture(uint32_t size, float beta, float contrast, float mean, float chroma,
                             uint64_t seed) {
  ImageF img(size, size);
  const std::vector<float> lum = spectrum_field(size, beta, seed);
  const std::vector<float> rg = chroma > 0 ? spectrum_field(size, beta, seed + 101) : std::vector<float>();
  const std::vector<float> by = chroma > 0 ? spectrum_field(size, beta, seed + 202) : std::vector<float>();
  const float* lut = srgb8_to_linear_table();
  auto linear = [&](float encoded) { return lut[std::lround(clamp01(encoded) * 255.0f)]; };
  for (size_t i = 0; i < lum.size(); ++i) {
    const float v = mean + contrast * lum[i];
    const float c1 = chroma > 0 ? chroma * contrast * rg[i] : 0.0f;
    const float c2 = chroma > 0 ? chroma * contrast * by[i] : 0.0f;
    float* t = &img.texels[i * 4];
    // Opponent axes on the encoded values: red-green, then blue against red and green.
    t[0] = linear(v + c1 + 0.5f * c2);
    t[1] = linear(v - c1 + 0.5f * c2);
    t[2] = linear(v - c2);
    t[3] = 1.0f;
  }
  return img;
}

}  // namespace triage::content

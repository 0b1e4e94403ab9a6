#include "triage/content/cook_cache.h"

#include <xxhash.h>

#include <bit>
#include <cstdio>
#include <cstring>

#include "triage/platform/file.h"

namespace triage::content {
namespace {

// An entry: this header, then the payload.
//   magic "TRCACHE1" | step name (16 bytes, zero-padded) | key lo, hi | payload bytes |
//   XXH3-64 of the payload
constexpr char kMagic[8] = {'T', 'R', 'C', 'A', 'C', 'H', 'E', '1'};
constexpr size_t kStepBytes = 16;
constexpr size_t kHeaderBytes = 8 + kStepBytes + 16 + 8 + 8;

void put_u64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i));
}
uint64_t get_u64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= uint64_t(p[i]) << (8 * i);
  return v;
}

}  // namespace

std::string CacheKey::hex() const {
  char s[33];
  std::snprintf(s, sizeof s, "%016llx%016llx", static_cast<unsigned long long>(hi),
                static_cast<unsigned long long>(lo));
  return s;
}

// ---- Blob ------------------------------------------------------------------------------
Blob& Blob::bytes(const void* p, size_t n) {
  const auto* b = static_cast<const uint8_t*>(p);
  data_.insert(data_.end(), b, b + n);
  return *this;
}
Blob& Blob::u32(uint32_t v) {
  const uint8_t b[4] = {uint8_t(v), uint8_t(v >> 8), uint8_t(v >> 16), uint8_t(v >> 24)};
  return bytes(b, 4);
}
Blob& Blob::u64(uint64_t v) {
  uint8_t b[8];
  put_u64(b, v);
  return bytes(b, 8);
}
Blob& Blob::f32(float v) {
  uint32_t u = 0;
  std::memcpy(&u, &v, 4);
  return u32(u);
}
Blob& Blob::str(const std::string& s) {
  u64(s.size());
  return bytes(s.data(), s.size());
}
Blob& Blob::floats(const std::vector<float>& v) {
  u64(v.size());
  // The layout is little-endian IEEE floats: on such a host, the memory as it is.
  static_assert(std::endian::native == std::endian::little, "Blob writes floats in the host's order");
  return bytes(v.data(), v.size() * sizeof(float));
}
Blob& Blob::byte_vector(const std::vector<uint8_t>& v) {
  u64(v.size());
  return bytes(v.data(), v.size());
}
Blob& Blob::digest(const void* p, size_t n) {
  const XXH128_hash_t h = XXH3_128bits(p, n);
  return u64(h.low64).u64(h.high64);
}
CacheKey Blob::key() const {
  const XXH128_hash_t h = XXH3_128bits(data_.data(), data_.size());
  return CacheKey{h.low64, h.high64};
}

// ---- BlobReader ------------------------------------------------------------------------
bool BlobReader::take(void* out, size_t n) {
  if (!ok_ || n > n_ - at_) {
    ok_ = false;
    std::memset(out, 0, n);
    return false;
  }
  std::memcpy(out, p_ + at_, n);
  at_ += n;
  return true;
}
uint8_t BlobReader::u8() {
  uint8_t v = 0;
  take(&v, 1);
  return v;
}
uint32_t BlobReader::u32() {
  uint8_t b[4];
  take(b, 4);
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}
uint64_t BlobReader::u64() {
  uint8_t b[8];
  take(b, 8);
  return get_u64(b);
}
float BlobReader::f32() {
  const uint32_t u = u32();
  float v = 0;
  std::memcpy(&v, &u, 4);
  return v;
}
std::string BlobReader::str() {
  const uint64_t n = u64();
  if (!ok_ || n > n_ - at_) {
    ok_ = false;
    return {};
  }
  std::string s(reinterpret_cast<const char*>(p_ + at_), size_t(n));
  at_ += size_t(n);
  return s;
}
std::vector<float> BlobReader::floats() {
  const uint64_t n = u64();
  if (!ok_ || n > (n_ - at_) / 4) {
    ok_ = false;
    return {};
  }
  std::vector<float> v(static_cast<size_t>(n));
  std::memcpy(v.data(), p_ + at_, v.size() * sizeof(float));  // little-endian, as Blob wrote them
  at_ += v.size() * sizeof(float);
  return v;
}
std::vector<uint8_t> BlobReader::byte_vector() {
  const uint64_t n = u64();
  if (!ok_ || n > n_ - at_) {
    ok_ = false;
    return {};
  }
  std::vector<uint8_t> v(p_ + at_, p_ + at_ + n);
  at_ += size_t(n);
  return v;
}

// ---- CookCache -------------------------------------------------------------------------
Error CookCache::open(const std::string& dir, std::string* detail) {
  dir_.clear();
  if (dir.empty()) return Error::Ok;
  if (Error e = platform::make_directories(dir); e != Error::Ok) {
    if (detail) *detail = "cannot create the cache directory " + dir;
    return e;
  }
  dir_ = dir;
  return Error::Ok;
}

std::string CookCache::entry_path(const char* step, const CacheKey& key) const {
  const std::string h = key.hex();
  return dir_ + "/" + step + "/" + h.substr(0, 2) + "/" + h;
}

bool CookCache::get(const char* step, const CacheKey& key, std::vector<uint8_t>* payload, std::string* note) {
  if (!enabled()) return false;
  const std::string path = entry_path(step, key);
  std::vector<uint8_t> file;
  if (platform::read_file(path, file) != Error::Ok) {
    ++misses_;
    return false;
  }
  const char* wrong = nullptr;
  char name[kStepBytes] = {};
  std::strncpy(name, step, kStepBytes - 1);
  if (file.size() < kHeaderBytes) {
    wrong = "shorter than its header";
  } else if (std::memcmp(file.data(), kMagic, 8) != 0) {
    wrong = "not a cache entry";
  } else if (std::memcmp(file.data() + 8, name, kStepBytes) != 0 ||
             get_u64(file.data() + 8 + kStepBytes) != key.lo ||
             get_u64(file.data() + 16 + kStepBytes) != key.hi) {
    wrong = "written for another step or key";
  } else if (get_u64(file.data() + 24 + kStepBytes) != file.size() - kHeaderBytes) {
    wrong = "cut short or extended (its length does not match its header)";
  } else if (XXH3_64bits(file.data() + kHeaderBytes, file.size() - kHeaderBytes) !=
             get_u64(file.data() + 32 + kStepBytes)) {
    wrong = "its checksum does not match its bytes";
  }
  if (wrong) {
    ++corrupt_;
    ++misses_;
    std::remove(path.c_str());
    if (note) *note = "corrupt cache entry " + path + " (" + wrong + "): removed, rebuilding it";
    return false;
  }
  payload->assign(file.begin() + long(kHeaderBytes), file.end());
  ++hits_;
  return true;
}

void CookCache::discard(const char* step, const CacheKey& key, std::string* note) {
  if (!enabled()) return;
  ++corrupt_;
  // It was counted a hit when read.
  --hits_;
  ++misses_;
  const std::string path = entry_path(step, key);
  std::remove(path.c_str());
  if (note) *note = "corrupt cache entry " + path + " (it does not decode): removed, rebuilding it";
}

Error CookCache::put(const char* step, const CacheKey& key, const std::vector<uint8_t>& payload,
                     std::string* detail) {
  if (!enabled()) return Error::Ok;
  const std::string path = entry_path(step, key);
  if (Error e = platform::make_directories(path.substr(0, path.rfind('/'))); e != Error::Ok) {
    if (detail) *detail = "cannot create " + path.substr(0, path.rfind('/'));
    return e;
  }
  std::vector<uint8_t> file(kHeaderBytes);
  std::memcpy(file.data(), kMagic, 8);
  std::strncpy(reinterpret_cast<char*>(file.data() + 8), step, kStepBytes - 1);
  put_u64(file.data() + 8 + kStepBytes, key.lo);
  put_u64(file.data() + 16 + kStepBytes, key.hi);
  put_u64(file.data() + 24 + kStepBytes, payload.size());
  put_u64(file.data() + 32 + kStepBytes, XXH3_64bits(payload.data(), payload.size()));
  file.insert(file.end(), payload.begin(), payload.end());
  return platform::write_file_atomic(path, file.data(), file.size(), detail);
}

// ---- The texture step ------------------------------------------------------------------
CacheKey texture_step_key(const CacheKey& tool, const std::string& name, const ImageF& image,
                          const TextureCookOptions& options) {
  Blob b;
  b.str("texture").u64(tool.lo).u64(tool.hi).str(name).u32(image.width).u32(image.height);
  b.digest(image.texels.data(), image.texels.size() * sizeof(float));
  b.u64(options.formats.size());
  for (uint32_t f : options.formats) b.u32(f);
  b.u32(uint32_t(options.effort));
  const ElevationParams& e = options.params;
  b.f32(e.viewing.display_width_px).f32(e.viewing.display_width_deg).f32(e.viewing.reference_luminance);
  b.u32(e.max_bands).f32(e.max_elevation);
  b.u8(e.table.chain_minimum ? 1 : 0).f32(e.table.masking_slope).f32(e.table.max_masking);
  b.f32(e.table.csf_exponent).f32(e.table.chroma_weight).f32(e.table.pooling);
  return b.key();
}

std::vector<uint8_t> encode_texture_step(const CookedTexture& t, const std::vector<GreyImage>& elevation) {
  Blob b;
  b.str(t.name).u32(t.width).u32(t.height).u8(t.has_alpha ? 1 : 0);
  b.u32(t.table.levels).f32(t.table.pooling).floats(t.table.elevation_mean).floats(t.table.luminance_mean);
  b.floats(t.table.luminance_quartiles).floats(t.table.spatial);
  b.u64(t.formats.size());
  for (const CookedFormat& f : t.formats) {
    b.u32(f.format).u64(f.levels.size());
    for (const CookedLevel& l : f.levels) {
      b.u32(l.width).u32(l.height).byte_vector(l.compressed).u32(l.raw_bytes);
      for (float m : l.mean_linear) b.f32(m);
    }
    b.floats(f.luminance_mean).floats(f.luminance_quartiles).floats(f.spatial);
  }
  b.u64(elevation.size());
  for (const GreyImage& g : elevation) b.u32(g.width).u32(g.height).floats(g.v);
  return b.data();
}

bool decode_texture_step(const std::vector<uint8_t>& payload, CookedTexture* t,
                         std::vector<GreyImage>* elevation) {
  BlobReader r(payload.data(), payload.size());
  CookedTexture o;
  o.name = r.str();
  o.width = r.u32();
  o.height = r.u32();
  o.has_alpha = r.u8() != 0;
  o.table.levels = r.u32();
  o.table.pooling = r.f32();
  o.table.elevation_mean = r.floats();
  o.table.luminance_mean = r.floats();
  o.table.luminance_quartiles = r.floats();
  o.table.spatial = r.floats();
  const uint64_t nf = r.u64();
  if (!r.ok() || nf > 64) return false;
  o.formats.resize(size_t(nf));
  for (CookedFormat& f : o.formats) {
    f.format = r.u32();
    const uint64_t nl = r.u64();
    if (!r.ok() || nl > 64) return false;
    f.levels.resize(size_t(nl));
    for (CookedLevel& l : f.levels) {
      l.width = r.u32();
      l.height = r.u32();
      l.compressed = r.byte_vector();
      l.raw_bytes = r.u32();
      for (float& m : l.mean_linear) m = r.f32();
    }
    f.luminance_mean = r.floats();
    f.luminance_quartiles = r.floats();
    f.spatial = r.floats();
  }
  const uint64_t ne = r.u64();
  if (!r.ok() || ne > 64) return false;
  std::vector<GreyImage> maps(static_cast<size_t>(ne));
  for (GreyImage& g : maps) {
    g.width = r.u32();
    g.height = r.u32();
    g.v = r.floats();
    if (r.ok() && g.v.size() != size_t(g.width) * g.height) return false;
  }
  if (!r.done()) return false;
  *t = std::move(o);
  *elevation = std::move(maps);
  return true;
}

// ---- The radiosity step ----------------------------------------------------------------
CacheKey radiosity_step_key(const CacheKey& tool, const radiosity::Scene& scene, const radiosity::Params& p) {
  Blob b;
  b.str("radiosity").u64(tool.lo).u64(tool.hi);
  b.f32(p.bf_epsilon).f32(p.min_area).u32(p.refine_passes).u32(p.max_iterations).f32(p.tolerance);
  b.u32(p.form_factor_samples).u32(uint32_t(p.linking)).u32(p.link_rays).f32(p.exact_link_rays).u32(p.seed);
  b.u8(p.closure_from_scratch ? 1 : 0);
  b.u64(scene.polygons.size());
  for (const radiosity::InputPolygon& q : scene.polygons) {
    b.u32(q.vertex_count);
    for (int k = 0; k < 4; ++k) b.f32(q.p[k].x).f32(q.p[k].y).f32(q.p[k].z).f32(q.uv[k].x).f32(q.uv[k].y);
    b.f32(q.reflectance.x).f32(q.reflectance.y).f32(q.reflectance.z);
    b.f32(q.emission.x).f32(q.emission.y).f32(q.emission.z);
    b.u32(q.object).u32(q.texture).u8(q.occludes ? 1 : 0);
  }
  return b.key();
}

std::vector<uint8_t> encode_radiosity_step(const radiosity::Solution& s) {
  Blob b;
  b.u64(s.elements.size());
  for (const radiosity::Element& e : s.elements) {
    b.u32(e.polygon).u32(e.parent).u32(e.first_child).u32(e.depth);
    for (int k = 0; k < 4; ++k) b.f32(e.st[k].x).f32(e.st[k].y);
    b.f32(e.centre.x).f32(e.centre.y).f32(e.centre.z).f32(e.area);
    b.f32(e.radiosity.x).f32(e.radiosity.y).f32(e.radiosity.z);
  }
  b.u32(s.root_count).u64(s.leaf_count).u64(s.link_count).u64(s.sampled_links).u64(s.link_rays_cast);
  b.u32(s.passes).u32(s.iterations).f32(s.residual);
  return b.data();
}

bool decode_radiosity_step(const std::vector<uint8_t>& payload, radiosity::Solution* s) {
  BlobReader r(payload.data(), payload.size());
  radiosity::Solution o;
  const uint64_t n = r.u64();
  // 76 bytes an element: a count the payload cannot hold is a corrupt entry, not an allocation.
  if (!r.ok() || n > payload.size() / 76) return false;
  o.elements.resize(size_t(n));
  for (radiosity::Element& e : o.elements) {
    e.polygon = r.u32();
    e.parent = r.u32();
    e.first_child = r.u32();
    e.depth = r.u32();
    for (int k = 0; k < 4; ++k) {
      e.st[k].x = r.f32();
      e.st[k].y = r.f32();
    }
    e.centre.x = r.f32();
    e.centre.y = r.f32();
    e.centre.z = r.f32();
    e.area = r.f32();
    e.radiosity.x = r.f32();
    e.radiosity.y = r.f32();
    e.radiosity.z = r.f32();
  }
  o.root_count = r.u32();
  o.leaf_count = size_t(r.u64());
  o.link_count = size_t(r.u64());
  o.sampled_links = size_t(r.u64());
  o.link_rays_cast = r.u64();
  o.passes = r.u32();
  o.iterations = r.u32();
  o.residual = r.f32();
  if (!r.done()) return false;
  // The hierarchy must hold together before anything walks it.
  for (const radiosity::Element& e : o.elements)
    if ((e.parent != radiosity::kNone && e.parent >= n) ||
        (e.first_child != radiosity::kNone && (n < 4 || e.first_child > n - 4)))
      return false;
  *s = std::move(o);
  return true;
}

}  // namespace triage::content

// The cook's per-asset cache (docs/cooking.md): each pure step of a cook (a texture's levels,
// encodings, tables and elevation maps; a scene's radiosity solution) is keyed by a hash of
// everything it reads (its inputs' bytes, its options, the cooking tool's identity) and its
// result stored under that key in a local directory. A second cook of unchanged inputs reads
// the results instead of computing them; the pack assembled from them is byte-identical to
// one cooked from scratch. Every entry carries its key, its length and a checksum of its
// bytes: an entry cut short, altered or written for another key is reported, removed and
// rebuilt, never used. Entries are written to a temporary file and renamed, so a cook killed
// mid-write or two cooks writing the same entry leave a whole entry or none.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "triage/content/elevation.h"
#include "triage/content/image.h"
#include "triage/content/pack_writer.h"
#include "triage/content/radiosity.h"
#include "triage/error.h"

namespace triage::content {

// A 128-bit content key (XXH3-128).
struct CacheKey {
  uint64_t lo = 0, hi = 0;
  std::string hex() const;  // 32 hex digits, hi first
  bool operator==(const CacheKey& o) const { return lo == o.lo && hi == o.hi; }
};

// Bytes in a fixed little-endian layout: the key material and the entries' payloads (field
// by field, never a struct's memory, so padding cannot enter a key).
class Blob {
 public:
  Blob& u8(uint8_t v) { return bytes(&v, 1); }
  Blob& u32(uint32_t v);
  Blob& u64(uint64_t v);
  Blob& f32(float v);
  Blob& str(const std::string& s);
  Blob& floats(const std::vector<float>& v);
  Blob& bytes(const void* p, size_t n);
  Blob& byte_vector(const std::vector<uint8_t>& v);
  // The XXH3-128 of n bytes in place of the bytes (for a key over a large input: the texels,
  // the tool's executable), so that the input is hashed where it lies, not copied first.
  Blob& digest(const void* p, size_t n);
  const std::vector<uint8_t>& data() const { return data_; }
  CacheKey key() const;  // XXH3-128 of the bytes

 private:
  std::vector<uint8_t> data_;
};

// Reads what Blob wrote; every read is bounds-checked (ok() false after any overrun).
class BlobReader {
 public:
  BlobReader(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  uint8_t u8();
  uint32_t u32();
  uint64_t u64();
  float f32();
  std::string str();
  std::vector<float> floats();
  std::vector<uint8_t> byte_vector();
  bool ok() const { return ok_; }
  bool done() const { return ok_ && at_ == n_; }

 private:
  bool take(void* out, size_t n);
  const uint8_t* p_;
  size_t n_, at_ = 0;
  bool ok_ = true;
};

// The steps' names (their entries' directories).
inline constexpr const char* kTextureStep = "texture";
inline constexpr const char* kRadiosityStep = "radiosity";

class CookCache {
 public:
  // `dir` empty: no cache (every get misses, put does nothing). Creates the directory.
  // FileWriteFailed with the reason when it cannot be made.
  Error open(const std::string& dir, std::string* detail);
  bool enabled() const { return !dir_.empty(); }
  const std::string& dir() const { return dir_; }

  // The entry of `step` under `key`: true with its payload; false when there is none, or
  // when it is not whole and right (then it is removed, counted in corrupt(), and `*note`
  // says what was wrong with it).
  bool get(const char* step, const CacheKey& key, std::vector<uint8_t>* payload, std::string* note);
  // Stores an entry atomically (temporary file, then rename).
  Error put(const char* step, const CacheKey& key, const std::vector<uint8_t>& payload, std::string* detail);
  // An entry that read back whole but did not decode: removed and counted as corrupt;
  // `*note` (optional) says so, as get() does.
  void discard(const char* step, const CacheKey& key, std::string* note);
  std::string entry_path(const char* step, const CacheKey& key) const;

  // Counts over this cook (get and put may be called from several threads at once).
  uint32_t hits() const { return hits_; }
  uint32_t misses() const { return misses_; }
  uint32_t corrupt() const { return corrupt_; }

 private:
  std::string dir_;
  std::atomic<uint32_t> hits_{0}, misses_{0}, corrupt_{0};
};

// The texture step's key: the tool's identity, the texture's name and level-0 texels, and
// the options that shape its cooking.
CacheKey texture_step_key(const CacheKey& tool, const std::string& name, const ImageF& image,
                          const TextureCookOptions& options);
std::vector<uint8_t> encode_texture_step(const CookedTexture& t, const std::vector<GreyImage>& elevation);
// False when the payload is not one encode_texture_step wrote.
bool decode_texture_step(const std::vector<uint8_t>& payload, CookedTexture* t,
                         std::vector<GreyImage>* elevation);

// The radiosity step's key: the tool's identity, every field of every polygon, the solver's
// parameters (not its progress callback or thread pool: they do not change the solution).
CacheKey radiosity_step_key(const CacheKey& tool, const radiosity::Scene& scene,
                            const radiosity::Params& params);
// The solution's elements and counts (not its link list or irradiance, which a pack does not
// hold: a solution read back has them empty).
std::vector<uint8_t> encode_radiosity_step(const radiosity::Solution& s);
bool decode_radiosity_step(const std::vector<uint8_t>& payload, radiosity::Solution* s);

}  // namespace triage::content

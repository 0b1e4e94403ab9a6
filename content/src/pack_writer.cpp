#include "triage/content/pack_writer.h"

#include <zstd.h>

#include <algorithm>
#include <cstring>

#include "triage/bytes.h"
#include "triage/content/mip.h"
#include "triage/content/scene_cook.h"
#include "triage/pack_format.h"
#include "triage/pack_reader.h"
#include "triage/platform/file.h"

namespace triage::content {

using bytes::store_f32;
using bytes::store_u16;
using bytes::store_u32;
using bytes::store_u64;

Error cook_texture(const std::string& name, const ImageF& level0, CookedTexture& out,
                   const TextureCookOptions& options, std::vector<GreyImage>* elevation_maps) {
  if (name.empty() || name.size() >= pack::kNameBytes) return Error::InvalidArgument;
  if (level0.width == 0 || level0.height == 0) return Error::InvalidArgument;
  if (level0.width > pack::kMaxTextureDim || level0.height > pack::kMaxTextureDim)
    return Error::ImageTooLarge;
  if (options.formats.empty() || options.formats.size() > pack::kMaxFormats) return Error::InvalidArgument;
  for (size_t f = 0; f < options.formats.size(); ++f)
    if (!pack::format_info(options.formats[f]) || (f > 0 && options.formats[f] <= options.formats[f - 1]))
      return Error::InvalidArgument;
  CookedTexture t;
  t.name = name;
  t.width = level0.width;
  t.height = level0.height;
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  if (!cctx) return Error::ArenaFull;
  auto zstd = [&](const std::vector<uint8_t>& raw, CookedLevel& lv) {
    lv.raw_bytes = uint32_t(raw.size());
    lv.compressed.resize(ZSTD_compressBound(raw.size()));
    const size_t n = ZSTD_compressCCtx(cctx, lv.compressed.data(), lv.compressed.size(), raw.data(),
                                       raw.size(), kZstdLevel);
    if (ZSTD_isError(n)) return false;
    lv.compressed.resize(n);
    return true;
  };
  const std::vector<ImageF> chain = build_mip_chain(level0);
  std::vector<std::vector<uint8_t>> srgb(chain.size());
  std::vector<ImageF> stored;  // what the GPU samples of RGBA8: the 8-bit levels, decoded
  for (size_t l = 0; l < chain.size(); ++l) {
    srgb[l] = encode_srgb8(chain[l]);
    if (l == 0)
      for (size_t i = 3; i < srgb[l].size(); i += 4) t.has_alpha = t.has_alpha || srgb[l][i] != 255;
    stored.push_back(decode_srgb8(srgb[l].data(), chain[l].width, chain[l].height));
  }
  std::vector<std::vector<ImageF>> decoded;  // per compressed format, its levels as decoded
  Error status = Error::Ok;
  for (uint32_t code : options.formats) {
    CookedFormat cf;
    cf.format = code;
    std::vector<ImageF> shown;
    for (size_t l = 0; l < chain.size() && status == Error::Ok; ++l) {
      CookedLevel lv;
      lv.width = chain[l].width;
      lv.height = chain[l].height;
      if (!pack::format_compressed(code)) {
        mean_rgba(stored[l], lv.mean_linear);
        if (!zstd(srgb[l], lv)) status = Error::InvalidArgument;
      } else {
        std::vector<uint8_t> blocks, back;
        status = astc_encode(srgb[l].data(), lv.width, lv.height, code, options.effort, &blocks);
        if (status == Error::Ok)
          status = astc_decode(blocks.data(), blocks.size(), lv.width, lv.height, code, &back);
        if (status != Error::Ok) break;
        shown.push_back(decode_srgb8(back.data(), lv.width, lv.height));
        mean_rgba(shown.back(), lv.mean_linear);
        if (!zstd(blocks, lv)) status = Error::InvalidArgument;
      }
      cf.levels.push_back(std::move(lv));
    }
    if (status != Error::Ok) break;
    if (pack::format_compressed(code)) decoded.push_back(std::move(shown));
    t.formats.push_back(std::move(cf));
  }
  ZSTD_freeCCtx(cctx);
  if (status != Error::Ok) return status;
  std::vector<const std::vector<ImageF>*> approximations;
  approximations.reserve(decoded.size());
  for (const std::vector<ImageF>& d : decoded) approximations.push_back(&d);
  std::vector<ApproximationTable> tables;
  t.table = compute_spatial_table(stored, options.params, elevation_maps, approximations, &tables);
  size_t next = 0;
  for (CookedFormat& cf : t.formats) {
    if (!pack::format_compressed(cf.format)) {  // the reference itself: no error on the diagonal
      cf.luminance_mean = t.table.luminance_mean;
      cf.luminance_quartiles = t.table.luminance_quartiles;
      cf.spatial.assign(ApproximationTable::value_count(t.table.levels), 0.0f);
      for (uint32_t m = 0; m < t.table.levels; ++m)
        for (uint32_t j = m + 1; j < t.table.levels; ++j)
          cf.spatial[ApproximationTable::index(t.table.levels, m, j)] = t.table.s(m, j);
    } else {
      cf.luminance_mean = std::move(tables[next].luminance_mean);
      cf.luminance_quartiles = std::move(tables[next].luminance_quartiles);
      cf.spatial = std::move(tables[next].spatial);
      ++next;
    }
  }
  out = std::move(t);
  return Error::Ok;
}

Error PackBuilder::add_texture(CookedTexture texture) {
  if (texture.name.empty() || texture.name.size() >= pack::kNameBytes) return Error::InvalidArgument;
  for (const CookedTexture& t : textures_)
    if (t.name == texture.name) return Error::InvalidArgument;
  // One pooling per pack: the runtime pools the frame with the tables' exponent.
  if (!(texture.table.pooling >= 1.0f && texture.table.pooling <= 16.0f)) return Error::InvalidArgument;
  if (!textures_.empty() && textures_.front().table.pooling != texture.table.pooling)
    return Error::InvalidArgument;
  textures_.push_back(std::move(texture));
  return Error::Ok;
}

Error PackBuilder::add_path(const std::string& name, const std::vector<CameraKey>& keys) {
  if (name.empty() || name.size() >= pack::kNameBytes || keys.empty()) return Error::InvalidArgument;
  for (const auto& p : paths_)
    if (p.first == name) return Error::InvalidArgument;
  for (size_t k = 1; k < keys.size(); ++k)
    if (!(keys[k].t > keys[k - 1].t)) return Error::InvalidArgument;
  paths_.emplace_back(name, keys);
  return Error::Ok;
}

namespace {
uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

struct SectionOut {
  uint32_t kind;
  uint32_t item_bytes;
  uint32_t item_count;
  std::vector<uint8_t> data;
};
}  // namespace

std::vector<uint8_t> PackBuilder::build() const {
  SectionOut tex{pack::kSectionTextures, pack::kTextureRecordBytes, 0, {}};
  SectionOut lvl{pack::kSectionLevels, pack::kLevelRecordBytes, 0, {}};
  SectionOut mip{pack::kSectionMipData, 1, 0, {}};
  SectionOut lper{pack::kSectionLevelPerception, pack::kLevelPerceptionBytes, 0, {}};
  SectionOut spat{pack::kSectionSpatial, 4, 0, {}};
  SectionOut tfmt{pack::kSectionTextureFormats, pack::kFormatRecordBytes, 0, {}};

  uint32_t first_level = 0;
  for (uint32_t ti = 0; ti < uint32_t(textures_.size()); ++ti) {
    const CookedTexture& t = textures_[ti];
    uint8_t rec[pack::kTextureRecordBytes] = {};
    std::copy(t.name.begin(), t.name.end(), rec);  // NUL padding: rec is zeroed
    uint8_t* q = rec + pack::kNameBytes;
    store_u32(q + 0, t.width);
    store_u32(q + 4, t.height);
    store_u32(q + 8, t.level_count());
    store_u32(q + 12, uint32_t(t.formats.size()));
    store_u32(q + 16, first_level);
    store_u32(q + 20, t.has_alpha ? 1u : 0u);
    tex.data.insert(tex.data.end(), rec, rec + sizeof rec);
    ++tex.item_count;
    for (const CookedFormat& cf : t.formats) {
      uint8_t fr[pack::kFormatRecordBytes];
      store_u32(fr, ti);
      store_u32(fr + 4, cf.format);
      tfmt.data.insert(tfmt.data.end(), fr, fr + sizeof fr);
      ++tfmt.item_count;
      for (size_t li = 0; li < cf.levels.size(); ++li) {
        const CookedLevel& l = cf.levels[li];
        mip.data.resize(align_up(mip.data.size(), pack::kLevelDataAlign), 0);
        const uint64_t off = mip.data.size();
        mip.data.insert(mip.data.end(), l.compressed.begin(), l.compressed.end());
        uint8_t lr[pack::kLevelRecordBytes] = {};
        store_u32(lr + 0, l.width);
        store_u32(lr + 4, l.height);
        store_u64(lr + 8, off);
        store_u32(lr + 16, uint32_t(l.compressed.size()));
        store_u32(lr + 20, l.raw_bytes);
        for (int c = 0; c < 4; ++c) store_f32(lr + 24 + 4 * c, l.mean_linear[c]);
        store_u64(lr + 40, pack_checksum(l.compressed.data(), l.compressed.size()));
        lvl.data.insert(lvl.data.end(), lr, lr + sizeof lr);
        ++lvl.item_count;
        uint8_t pr[pack::kLevelPerceptionBytes] = {};
        store_f32(pr + 0, t.table.elevation_mean[li]);  // masking is the original content's
        store_f32(pr + 4, cf.luminance_mean[li]);
        for (uint32_t k = 0; k < 4; ++k)
          store_u16(pr + 8 + 2 * k, pack::encode_quartile(cf.luminance_quartiles[size_t(li) * 4 + k]));
        lper.data.insert(lper.data.end(), pr, pr + sizeof pr);
        ++lper.item_count;
      }
      for (float v : cf.spatial) {
        uint8_t f[4];
        store_f32(f, v);
        spat.data.insert(spat.data.end(), f, f + 4);
        ++spat.item_count;
      }
      first_level += uint32_t(cf.levels.size());
    }
  }
  mip.item_count = uint32_t(mip.data.size());

  std::vector<const SectionOut*> sections = {&tex, &tfmt, &lvl, &lper, &spat};
  SectionOut spol{pack::kSectionSpatialPooling, pack::kSpatialPoolingBytes, 0, {}};
  if (!textures_.empty()) {
    spol.data.assign(pack::kSpatialPoolingBytes, 0);
    store_f32(spol.data.data(), textures_.front().table.pooling);
    spol.item_count = 1;
    sections.push_back(&spol);
  }
  SectionOut radh{pack::kSectionRadiosityHeader, pack::kRadiosityHeaderBytes, 0, {}};
  SectionOut rpol{pack::kSectionRadiosityPolygons, pack::kRadiosityPolygonBytes, 0, {}};
  SectionOut rele{pack::kSectionRadiosityElements, pack::kRadiosityElementBytes, 0, {}};
  SectionOut rord{pack::kSectionRadiosityOrder, pack::kRadiosityOrderBytes, 0, {}};
  SectionOut robj{pack::kSectionRadiosityObjects, pack::kRadiosityObjectBytes, 0, {}};
  SectionOut rvtx{pack::kSectionRadiosityVertices, pack::kRadiosityVertexBytes, 0, {}};
  SectionOut rshd{pack::kSectionRadiosityShading, pack::kRadiosityShadingBytes, 0, {}};
  if (radiosity_) {
    const CookedRadiosity& r = *radiosity_;
    auto put_u32 = [](std::vector<uint8_t>& v, uint32_t x) {
      uint8_t b[4];
      store_u32(b, x);
      v.insert(v.end(), b, b + 4);
    };
    auto put_f32 = [](std::vector<uint8_t>& v, float x) {
      uint8_t b[4];
      store_f32(b, x);
      v.insert(v.end(), b, b + 4);
    };
    put_u32(radh.data, uint32_t(r.polygons.size()));
    put_u32(radh.data, uint32_t(r.elements.size()));
    put_u32(radh.data, uint32_t(r.leaf_count));
    put_u32(radh.data, r.default_elements);
    put_u32(radh.data, uint32_t(r.criterion));
    put_f32(radh.data, r.threshold);
    put_f32(radh.data, r.exposure);
    put_u32(radh.data, uint32_t(r.order[0].size()));
    radh.item_count = 1;
    for (const radiosity::InputPolygon& p : r.polygons) {
      const size_t start = rpol.data.size();
      put_u32(rpol.data, p.vertex_count);
      put_u32(rpol.data, p.object);
      put_u32(rpol.data, p.texture);
      put_u32(rpol.data, 0);
      for (int k = 0; k < 4; ++k)
        for (int c = 0; c < 3; ++c) put_f32(rpol.data, k < int(p.vertex_count) ? p.p[k][c] : 0.0f);
      for (int k = 0; k < 4; ++k)
        for (int c = 0; c < 2; ++c) put_f32(rpol.data, k < int(p.vertex_count) ? p.uv[k][c] : 0.0f);
      for (int c = 0; c < 3; ++c) put_f32(rpol.data, p.reflectance[c]);
      for (int c = 0; c < 3; ++c) put_f32(rpol.data, p.emission[c]);
      rpol.data.resize(start + pack::kRadiosityPolygonBytes, 0);
      ++rpol.item_count;
    }
    for (const radiosity::Element& e : r.elements) {
      put_u32(rele.data, e.polygon);
      put_u32(rele.data, e.parent);
      put_u32(rele.data, e.first_child);
      put_u32(rele.data, e.depth);
      for (int k = 0; k < 4; ++k)
        for (int c = 0; c < 2; ++c)
          put_f32(rele.data, k < int(r.polygons[e.polygon].vertex_count) ? e.st[k][c] : 0.0f);
      for (int c = 0; c < 3; ++c) put_f32(rele.data, e.radiosity[c]);
      put_f32(rele.data, e.area);
      ++rele.item_count;
    }
    for (int o = 0; o < 2; ++o)
      for (size_t k = 0; k < r.order[o].size(); ++k) {
        put_u32(rord.data, r.order[o][k]);
        put_f32(rord.data, r.keys[o][k]);
        ++rord.item_count;
      }
    for (const std::string& name : r.objects) {
      uint8_t rec[pack::kRadiosityObjectBytes] = {};
      std::copy(name.begin(), name.begin() + long(std::min<size_t>(name.size(), pack::kNameBytes - 1)), rec);
      robj.data.insert(robj.data.end(), rec, rec + sizeof rec);
      ++robj.item_count;
    }
    const simplify::DisplayedMesh& dm = r.default_mesh;
    for (size_t i = 0; i < dm.elements.size(); ++i) {
      const size_t start = rvtx.data.size();
      put_u32(rvtx.data, dm.elements[i]);
      for (int k = 0; k < 4; ++k)
        for (int c = 0; c < 3; ++c) put_f32(rvtx.data, dm.corner_radiosity[i * 4 + k][c]);
      rvtx.data.resize(start + pack::kRadiosityVertexBytes, 0);
      ++rvtx.item_count;
    }
    for (const SurfaceShading& sh : r.shading) {
      put_f32(rshd.data, sh.rd);
      put_f32(rshd.data, sh.rs);
      put_f32(rshd.data, sh.phong);
      put_u32(rshd.data, 0);
      for (const glm::vec3& n : sh.normal)
        for (int c = 0; c < 3; ++c) put_f32(rshd.data, n[c]);
      ++rshd.item_count;
    }
    for (const SectionOut* x : {&radh, &rpol, &rele, &rord, &robj, &rvtx}) sections.push_back(x);
    if (rshd.item_count) sections.push_back(&rshd);
  }
  SectionOut path{pack::kSectionPaths, pack::kPathRecordBytes, 0, {}};
  SectionOut pkey{pack::kSectionPathKeys, pack::kPathKeyBytes, 0, {}};
  if (!paths_.empty()) {
    uint32_t first = 0;
    for (const auto& [name, keys] : paths_) {
      uint8_t r[pack::kPathRecordBytes] = {};
      std::copy(name.begin(), name.end(), r);
      store_u32(r + 40, first);
      store_u32(r + 44, uint32_t(keys.size()));
      path.data.insert(path.data.end(), r, r + sizeof r);
      ++path.item_count;
      for (const CameraKey& k : keys) {
        uint8_t kr[pack::kPathKeyBytes] = {};
        store_f32(kr, k.t);
        for (int c = 0; c < 3; ++c) {
          store_f32(kr + 4 + 4 * c, k.position[c]);
          store_f32(kr + 16 + 4 * c, k.look_at[c]);
        }
        pkey.data.insert(pkey.data.end(), kr, kr + sizeof kr);
        ++pkey.item_count;
      }
      first += uint32_t(keys.size());
    }
    sections.push_back(&path);
    sections.push_back(&pkey);
  }
  sections.push_back(&mip);
  const uint32_t count = uint32_t(sections.size());
  const uint64_t table_end = pack::kHeaderBytes + uint64_t(count) * pack::kSectionEntryBytes;
  std::vector<uint8_t> out(table_end, 0);
  std::vector<uint8_t> table(uint64_t(count) * pack::kSectionEntryBytes, 0);
  for (uint32_t i = 0; i < count; ++i) {
    const SectionOut& s = *sections[i];
    out.resize(align_up(out.size(), pack::kSectionAlign), 0);
    const uint64_t off = out.size();
    out.insert(out.end(), s.data.begin(), s.data.end());
    uint8_t* e = table.data() + i * pack::kSectionEntryBytes;
    store_u32(e + 0, s.kind);
    store_u32(e + 4, 0);
    store_u64(e + 8, off);
    store_u64(e + 16, s.data.size());
    store_u64(e + 24, pack_checksum(s.data.data(), s.data.size()));
    store_u32(e + 32, s.item_count);
    store_u32(e + 36, s.item_bytes);
    store_u64(e + 40, 0);
  }
  std::memcpy(out.data() + pack::kHeaderBytes, table.data(), table.size());
  uint8_t* h = out.data();
  std::memcpy(h + pack::header::kMagicAt, pack::kMagic, sizeof pack::kMagic);
  store_u32(h + pack::header::kVersionAt, pack::kVersion);
  store_u32(h + pack::header::kHeaderBytesAt, pack::kHeaderBytes);
  store_u32(h + pack::header::kSectionCountAt, count);
  store_u32(h + pack::header::kFlagsAt, 0);
  store_u64(h + pack::header::kFileBytesAt, out.size());
  store_u64(h + pack::header::kTableOffsetAt, pack::kHeaderBytes);
  store_u64(h + pack::header::kTableChecksumAt, pack_checksum(table.data(), table.size()));
  store_u64(h + pack::header::kReservedAt, 0);
  store_u64(h + pack::header::kHeaderChecksumAt, pack_checksum(h, pack::header::kHeaderChecksumAt));
  return out;
}

Error PackBuilder::write(const std::string& path, std::string* detail) const {
  const std::vector<uint8_t> bytes = build();
  return platform::write_file_atomic(path, bytes.data(), bytes.size(), detail);
}

}  // namespace triage::content

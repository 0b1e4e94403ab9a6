#include "triage/content/judge.h"

#include <zstd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "triage/content/astc.h"
#include "triage/content/image_metrics.h"
#include "triage/content/mip.h"

namespace triage::content::judge {

namespace {

// A stored level back as the GPU samples it: its sRGB8 texels (RGBA8 as stored, ASTC decoded).
Error decode_level(const CookedFormat& f, const CookedLevel& lv, std::vector<uint8_t>* srgb,
                   std::string* detail) {
  std::vector<uint8_t> raw(lv.raw_bytes);
  const size_t n = ZSTD_decompress(raw.data(), raw.size(), lv.compressed.data(), lv.compressed.size());
  if (ZSTD_isError(n) || n != raw.size()) {
    if (detail) *detail = "a cooked level does not decompress";
    return Error::DecompressFailed;
  }
  if (!pack::format_compressed(f.format)) {
    *srgb = std::move(raw);
    return Error::Ok;
  }
  return astc_decode(raw.data(), raw.size(), lv.width, lv.height, f.format, srgb);
}

double mean_luminance(const ImageF& img) {
  double s = 0;
  for (size_t i = 0; i < img.texel_count(); ++i) {
    const float* t = &img.texels[i * 4];
    s += perception::luminance(t[0], t[1], t[2]);
  }
  return img.texel_count() ? s / double(img.texel_count()) : 0.0;
}

}  // namespace

Error prepare(const std::string& name, const ImageF& level0, const Options& o,
              const metrics::Butteraugli& judge, Prepared* out, std::string* detail) {
  out->name = name;
  out->rows.clear();
  out->decoded.clear();
  out->decoded_formats.clear();
  std::vector<Row>* rows = &out->rows;
  CookedTexture t;
  if (Error e = cook_texture(name, level0, t, o.cook); e != Error::Ok) {
    if (detail) *detail = "cooking the texture";
    return e;
  }
  const uint32_t levels = t.level_count();
  // Every format's levels as the GPU samples them, linear (and the 8-bit reference).
  std::vector<std::vector<ImageF>> shown(t.formats.size());
  std::vector<std::vector<uint8_t>> reference(levels);
  for (size_t f = 0; f < t.formats.size(); ++f) {
    const CookedFormat& cf = t.formats[f];
    for (uint32_t l = 0; l < levels; ++l) {
      std::vector<uint8_t> srgb;
      if (Error e = decode_level(cf, cf.levels[l], &srgb, detail); e != Error::Ok) return e;
      shown[f].push_back(decode_srgb8(srgb.data(), cf.levels[l].width, cf.levels[l].height));
      if (!pack::format_compressed(cf.format)) reference[l] = std::move(srgb);
    }
  }
  if (reference[0].empty()) {  // no RGBA8 among the formats: the reference is the 8-bit chain still
    const std::vector<ImageF> chain = build_mip_chain(level0);
    for (uint32_t l = 0; l < levels; ++l) reference[l] = encode_srgb8(chain[l]);
  }
  out->stored.clear();
  for (uint32_t l = 0; l < levels; ++l)
    out->stored.push_back(
        decode_srgb8(reference[l].data(), t.formats[0].levels[l].width, t.formats[0].levels[l].height));
  for (size_t f = 0; f < t.formats.size(); ++f)
    if (pack::format_compressed(t.formats[f].format)) {
      out->decoded.push_back(shown[f]);
      out->decoded_formats.push_back(t.formats[f].format);
    }
  metrics::LabFrame ref_lab, test_lab;
  for (uint32_t d = o.first_display; d < std::min(o.display_levels, levels); ++d) {
    const uint32_t w = t.formats[0].levels[d].width, h = t.formats[0].levels[d].height;
    if (w < 8 || h < 8) break;
    const ImageF ref = decode_srgb8(reference[d].data(), w, h);
    const double ref_mean = mean_luminance(ref);
    metrics::to_lab(reference[d].data(), w, h, ref_lab);
    for (size_t f = 0; f < t.formats.size(); ++f) {
      const CookedFormat& cf = t.formats[f];
      const bool compressed = pack::format_compressed(cf.format);
      for (uint32_t j = d + (compressed ? 0 : 1); j <= d + o.max_drop && j < levels; ++j) {
        const ImageF up = j == d ? shown[f][d] : magnify_like_sampler(shown[f][j], w, h);
        const std::vector<uint8_t> up8 = encode_srgb8(up);
        Row r;
        r.texture = name;
        r.format = cf.format;
        r.display = d;
        r.first = j;
        r.width = w;
        r.height = h;
        r.spatial = double(cf.spatial[ApproximationTable::index(levels, d, j)]);
        metrics::ButteraugliScore b;
        if (Error e = judge.score(reference[d].data(), up8.data(), w, h, &b, nullptr, detail); e != Error::Ok)
          return e;
        r.butteraugli = b.norm3;
        r.butteraugli_max = b.max;
        // The shown image as the display quantises it, like the reference.
        const ImageF q = decode_srgb8(up8.data(), w, h);
        double mad = 0;
        for (size_t i = 0; i < ref.texel_count(); ++i) {
          const float* a = &ref.texels[i * 4];
          const float* c = &q.texels[i * 4];
          mad += std::fabs(perception::luminance(a[0], a[1], a[2]) - perception::luminance(c[0], c[1], c[2]));
        }
        r.luma_mad = ref_mean > 0 ? mad / double(ref.texel_count()) / ref_mean : 0.0;
        metrics::to_lab(up8.data(), w, h, test_lab);
        r.delta_e = metrics::compare(ref_lab, test_lab).delta_e_mean;
        rows->push_back(std::move(r));
      }
    }
  }
  return Error::Ok;
}

void estimate(Prepared& t, const ElevationParams& params) {
  std::vector<const std::vector<ImageF>*> approximations;
  for (const std::vector<ImageF>& d : t.decoded) approximations.push_back(&d);
  std::vector<ApproximationTable> tables;
  const SpatialTable table = compute_spatial_table(t.stored, params, nullptr, approximations, &tables);
  for (Row& r : t.rows) {
    if (!pack::format_compressed(r.format)) {
      r.spatial = double(table.s(r.display, r.first));
      continue;
    }
    for (size_t f = 0; f < t.decoded_formats.size(); ++f)
      if (t.decoded_formats[f] == r.format) r.spatial = double(tables[f].s(r.display, r.first));
  }
}

double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = a.size();
  if (n < 3 || b.size() != n) return 0.0;
  auto ranks = [n](const std::vector<double>& v) {
    std::vector<size_t> idx(n);
    for (size_t i = 0; i < n; ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](size_t x, size_t y) { return v[x] < v[y]; });
    std::vector<double> r(n);
    for (size_t i = 0; i < n;) {
      size_t k = i;
      while (k + 1 < n && v[idx[k + 1]] == v[idx[i]]) ++k;
      for (size_t m = i; m <= k; ++m) r[idx[m]] = 0.5 * double(i + k);
      i = k + 1;
    }
    return r;
  };
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) {
    ma += ra[i];
    mb += rb[i];
  }
  ma /= double(n);
  mb /= double(n);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

Summary summarize(const std::vector<Row>& rows, double max_distance, double tie) {
  Summary s;
  uint32_t first = ~0u, displays = 0;
  for (const Row& r : rows) {
    displays = std::max(displays, r.display + 1);
    first = std::min(first, r.display);
  }
  for (uint32_t d = first; d < displays; ++d) {
    // Across textures, per (format, drop).
    std::vector<std::pair<uint32_t, uint32_t>> keys;
    for (const Row& r : rows)
      if (r.display == d &&
          std::find(keys.begin(), keys.end(), std::make_pair(r.format, r.drop())) == keys.end())
        keys.emplace_back(r.format, r.drop());
    std::sort(keys.begin(), keys.end());
    double sum_s = 0, sum_l = 0, sum_e = 0;
    size_t groups = 0;
    for (const auto& [format, drop] : keys) {
      std::vector<double> judge, sp, luma, de;
      for (const Row& r : rows)
        if (r.display == d && r.format == format && r.drop() == drop) {
          judge.push_back(r.butteraugli);
          sp.push_back(r.spatial);
          luma.push_back(r.luma_mad);
          de.push_back(r.delta_e);
        }
      if (judge.size() < 3) continue;
      Summary::Group g;
      g.display = d;
      g.format = format;
      g.drop = drop;
      g.textures = judge.size();
      g.rho_spatial = spearman(sp, judge);
      g.rho_luma = spearman(luma, judge);
      g.rho_delta_e = spearman(de, judge);
      sum_s += g.rho_spatial;
      sum_l += g.rho_luma;
      sum_e += g.rho_delta_e;
      ++groups;
      s.groups.push_back(g);
    }
    const double ng = double(std::max<size_t>(groups, 1));
    s.mean_rho_spatial.push_back(sum_s / ng);
    s.mean_rho_luma.push_back(sum_l / ng);
    s.mean_rho_delta_e.push_back(sum_e / ng);
    // Across every approximation at this displayed level.
    {
      std::vector<double> judge, sp, luma, de;
      for (const Row& r : rows)
        if (r.display == d && r.butteraugli > 0 && r.butteraugli <= max_distance && r.spatial > 0) {
          judge.push_back(r.butteraugli);
          sp.push_back(r.spatial);
          luma.push_back(r.luma_mad);
          de.push_back(r.delta_e);
        }
      s.pooled_rho_spatial.push_back(spearman(sp, judge));
      s.pooled_rho_luma.push_back(spearman(luma, judge));
      s.pooled_rho_delta_e.push_back(spearman(de, judge));
    }
    // Within each texture: pairs of its approximations at this displayed level.
    Summary::Within w;
    w.display = d;
    size_t agree_s = 0, agree_l = 0, agree_e = 0;
    for (size_t a = 0; a < rows.size(); ++a) {
      const Row& x = rows[a];
      if (x.display != d || x.butteraugli > max_distance) continue;
      for (size_t b = a + 1; b < rows.size(); ++b) {
        const Row& y = rows[b];
        if (y.display != d || y.texture != x.texture || y.butteraugli > max_distance) continue;
        const double dj = x.butteraugli - y.butteraugli;
        if (std::fabs(dj) <= tie) continue;
        ++w.pairs;
        agree_s += (x.spatial - y.spatial) * dj > 0;
        agree_l += (x.luma_mad - y.luma_mad) * dj > 0;
        agree_e += (x.delta_e - y.delta_e) * dj > 0;
      }
    }
    const double np = double(std::max<size_t>(w.pairs, 1));
    w.spatial = double(agree_s) / np;
    w.luma = double(agree_l) / np;
    w.delta_e = double(agree_e) / np;
    s.within.push_back(w);
  }
  return s;
}

bool set_table_param(ElevationParams& p, const std::string& name, double v, std::string* why) {
  auto range = [&](double lo, double hi) {
    if (v >= lo && v <= hi) return true;
    if (why) *why = name + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    return false;
  };
  ElevationParams::Table& t = p.table;
  if (name == "chain-minimum") {
    if (v != 0 && v != 1) {
      if (why) *why = "chain-minimum must be 0 or 1";
      return false;
    }
    t.chain_minimum = v != 0;
  } else if (name == "masking-slope") {
    if (!range(0, 2)) return false;
    t.masking_slope = float(v);
  } else if (name == "max-masking") {
    if (!range(1, 100)) return false;
    t.max_masking = float(v);
  } else if (name == "csf-exponent") {
    if (!range(0, 4)) return false;
    t.csf_exponent = float(v);
  } else if (name == "pooling") {
    if (!range(1, 8)) return false;
    t.pooling = float(v);
  } else if (name == "chroma-weight") {
    if (!range(0, 100)) return false;
    t.chroma_weight = float(v);
  } else {
    if (why)
      *why = "unknown table term '" + name +
             "' (chain-minimum, masking-slope, max-masking, csf-exponent, chroma-weight, pooling)";
    return false;
  }
  return true;
}

bool parse_table_param(ElevationParams& p, const std::string& a, std::string* why) {
  const size_t eq = a.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) {
    if (why) *why = "'" + a + "' is not NAME=VALUE";
    return false;
  }
  char* end = nullptr;
  const std::string value = a.substr(eq + 1);
  const double v = std::strtod(value.c_str(), &end);
  if (!end || *end) {
    if (why) *why = "'" + value + "' is not a number";
    return false;
  }
  return set_table_param(p, a.substr(0, eq), v, why);
}

}  // namespace triage::content::judge

// Mip chains, sRGB conversion and image import.
#include <gtest/gtest.h>
#include <stb_image_write.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "support/alloc_counter.h"
#include "support/temp_dir.h"
#include "support/test_images.h"
#include "triage/color.h"
#include "triage/content/image_import.h"
#include "triage/content/mip.h"
#include "triage/pack_format.h"

using namespace triage;
using namespace triage::content;

namespace {
ImageF grey(uint32_t w, uint32_t h, std::initializer_list<float> values) {
  ImageF img(w, h);
  size_t i = 0;
  for (float v : values) {
    for (int c = 0; c < 3; ++c) img.texels[i * 4 + c] = v;
    img.texels[i * 4 + 3] = 1.0f;
    ++i;
  }
  return img;
}
}  // namespace

TEST(Color, Srgb8RoundTripsExactly) {
  const float* lut = srgb8_to_linear_table();
  for (int i = 0; i < 256; ++i) EXPECT_EQ(linear_to_srgb8(lut[i]), i) << "code " << i;
  EXPECT_NEAR(srgb_to_linear(0.5f), 0.214041f, 1e-5f);
  EXPECT_NEAR(linear_to_srgb(0.214041f), 0.5f, 1e-5f);
}

TEST(Mip, HandComputedPowerOfTwo) {
  // 4x2 -> 2x1 -> 1x1, box filter in linear light.
  const ImageF l0 = grey(4, 2,
                         {0.0f, 0.2f, 0.4f, 0.6f,  //
                          0.2f, 0.2f, 1.0f, 0.2f});
  const std::vector<ImageF> chain = build_mip_chain(l0);
  ASSERT_EQ(chain.size(), 3u);
  EXPECT_EQ(chain[1].width, 2u);
  EXPECT_EQ(chain[1].height, 1u);
  EXPECT_NEAR(chain[1].at(0, 0)[0], (0.0f + 0.2f + 0.2f + 0.2f) / 4, 1e-6f);
  EXPECT_NEAR(chain[1].at(1, 0)[0], (0.4f + 0.6f + 1.0f + 0.2f) / 4, 1e-6f);
  EXPECT_NEAR(chain[2].at(0, 0)[0], (0.15f + 0.55f) / 2, 1e-6f);
  EXPECT_EQ(chain[2].width, 1u);
}

TEST(Mip, HandComputedOddSizeUsesAreaWeights) {
  // 5 -> 2 on one axis: texel 0 covers source [0, 2.5): weights 0.4, 0.4, 0.2.
  const ImageF l0 = grey(5, 1, {1.0f, 0.0f, 0.5f, 0.0f, 0.25f});
  const ImageF l1 = downsample(l0);
  ASSERT_EQ(l1.width, 2u);
  ASSERT_EQ(l1.height, 1u);
  EXPECT_NEAR(l1.at(0, 0)[0], 0.4f * 1.0f + 0.4f * 0.0f + 0.2f * 0.5f, 1e-6f);
  EXPECT_NEAR(l1.at(1, 0)[0], 0.2f * 0.5f + 0.4f * 0.0f + 0.4f * 0.25f, 1e-6f);
  // 3 -> 1: the three texels equally.
  const ImageF l2 = downsample(grey(3, 1, {0.3f, 0.6f, 0.9f}));
  EXPECT_NEAR(l2.at(0, 0)[0], 0.6f, 1e-6f);
}

TEST(Mip, NonPowerOfTwoChainSizesAndMeanPreserved) {
  const ImageF l0 = test::random_image(155, 23, 5);
  const std::vector<ImageF> chain = build_mip_chain(l0);
  const uint32_t expect[][2] = {{155, 23}, {77, 11}, {38, 5}, {19, 2}, {9, 1}, {4, 1}, {2, 1}, {1, 1}};
  ASSERT_EQ(chain.size(), std::size(expect));
  ASSERT_EQ(chain.size(), pack::mip_level_count(155, 23));
  float m0[4];
  mean_rgba(l0, m0);
  for (size_t l = 0; l < chain.size(); ++l) {
    EXPECT_EQ(chain[l].width, expect[l][0]);
    EXPECT_EQ(chain[l].height, expect[l][1]);
    float m[4];
    mean_rgba(chain[l], m);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(m[c], m0[c], 2e-4f) << "level " << l << " keeps the mean";
  }
  EXPECT_EQ(pack::mip_level_count(1024, 704), 11u);
}

TEST(Mip, TransparentTexelsDoNotBleedColour) {
  ImageF img(2, 1);
  float* a = img.at(0, 0);
  a[0] = 1;
  a[1] = 0;
  a[2] = 0;
  a[3] = 1;  // opaque red
  float* b = img.at(1, 0);
  b[0] = 0;
  b[1] = 1;
  b[2] = 0;
  b[3] = 0;  // fully transparent green
  const ImageF l1 = downsample(img);
  EXPECT_NEAR(l1.at(0, 0)[0], 1.0f, 1e-6f);
  EXPECT_NEAR(l1.at(0, 0)[1], 0.0f, 1e-6f);
  EXPECT_NEAR(l1.at(0, 0)[3], 0.5f, 1e-6f);
}

using triage::test::TempDir;

TEST(ImageImport, EveryFormatAndChannelCount) {
  TempDir dir;
  // A 3x2 image: code values chosen so that 8-bit decode is exact.
  const uint8_t rgba[] = {255, 0,  0,  255, 0,   255, 0,   128, 0,   0,   255, 0,
                          10,  20, 30, 255, 128, 128, 128, 255, 255, 255, 255, 255};
  uint8_t grey1[6], grey2[12], rgb[18];
  for (int i = 0; i < 6; ++i) {
    grey1[i] = rgba[i * 4 + 1];
    grey2[i * 2] = rgba[i * 4 + 1];
    grey2[i * 2 + 1] = rgba[i * 4 + 3];
    for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = rgba[i * 4 + c];
  }
  ASSERT_TRUE(stbi_write_png((dir / "g.png").c_str(), 3, 2, 1, grey1, 3));
  ASSERT_TRUE(stbi_write_png((dir / "ga.png").c_str(), 3, 2, 2, grey2, 6));
  ASSERT_TRUE(stbi_write_png((dir / "rgb.png").c_str(), 3, 2, 3, rgb, 9));
  ASSERT_TRUE(stbi_write_png((dir / "rgba.png").c_str(), 3, 2, 4, rgba, 12));
  ASSERT_TRUE(stbi_write_bmp((dir / "rgb.bmp").c_str(), 3, 2, 3, rgb));
  ASSERT_TRUE(stbi_write_tga((dir / "rgba.tga").c_str(), 3, 2, 4, rgba));
  ASSERT_TRUE(stbi_write_jpg((dir / "rgb.jpg").c_str(), 3, 2, 3, rgb, 95));
  const float* lut = srgb8_to_linear_table();

  auto load = [&](const char* name, int want_channels) {
    ImageF img;
    content::ImportInfo info;
    std::string detail;
    EXPECT_EQ(content::load_image(dir / name, img, &info, &detail), Error::Ok) << name << ": " << detail;
    EXPECT_EQ(img.width, 3u);
    EXPECT_EQ(img.height, 2u);
    EXPECT_EQ(info.channels_in_file, want_channels) << name;
    return img;
  };
  const ImageF g = load("g.png", 1);
  const ImageF ga = load("ga.png", 2);
  const ImageF c3 = load("rgb.png", 3);
  const ImageF c4 = load("rgba.png", 4);
  const ImageF bmp = load("rgb.bmp", 3);
  const ImageF tga = load("rgba.tga", 4);
  const ImageF jpg = load("rgb.jpg", 3);
  for (int i = 0; i < 6; ++i) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_FLOAT_EQ(g.texels[i * 4 + c], lut[rgba[i * 4 + 1]]) << "grey replicated";
      EXPECT_FLOAT_EQ(ga.texels[i * 4 + c], lut[rgba[i * 4 + 1]]);
      EXPECT_FLOAT_EQ(c3.texels[i * 4 + c], lut[rgba[i * 4 + c]]) << "sRGB decoded to linear";
      EXPECT_FLOAT_EQ(c4.texels[i * 4 + c], lut[rgba[i * 4 + c]]);
      EXPECT_FLOAT_EQ(bmp.texels[i * 4 + c], lut[rgba[i * 4 + c]]);
      EXPECT_FLOAT_EQ(tga.texels[i * 4 + c], lut[rgba[i * 4 + c]]);
      EXPECT_NEAR(jpg.texels[i * 4 + c], lut[rgba[i * 4 + c]], 0.25f) << "lossy, but the right image";
    }
    EXPECT_FLOAT_EQ(g.texels[i * 4 + 3], 1.0f);
    EXPECT_FLOAT_EQ(ga.texels[i * 4 + 3], float(rgba[i * 4 + 3]) / 255.0f) << "alpha stays linear";
    EXPECT_FLOAT_EQ(c4.texels[i * 4 + 3], float(rgba[i * 4 + 3]) / 255.0f);
    EXPECT_FLOAT_EQ(c3.texels[i * 4 + 3], 1.0f);
  }
}

TEST(ImageImport, BadInputGetsSpecificErrors) {
  TempDir dir;
  ImageF img;
  std::string detail;
  EXPECT_EQ(content::load_image(dir / "missing.png", img, nullptr, &detail), Error::FileNotFound);
  const uint8_t junk[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(content::decode_image(junk, sizeof junk, img, nullptr, &detail), Error::ImageDecodeFailed);
  EXPECT_FALSE(detail.empty());
  EXPECT_EQ(content::decode_image(junk, 0, img, nullptr, &detail), Error::ImageDecodeFailed);
  // A BMP header claiming 20000 x 20000 is refused before decoding.
  std::vector<uint8_t> bmp;
  const uint8_t rgb[3] = {1, 2, 3};
  stbi_write_bmp_to_func(
      [](void* ctx, void* d, int n) {
        auto* v = static_cast<std::vector<uint8_t>*>(ctx);
        v->insert(v->end(), static_cast<uint8_t*>(d), static_cast<uint8_t*>(d) + n);
      },
      &bmp, 1, 1, 3, rgb);
  ASSERT_GT(bmp.size(), 26u);
  const int32_t big = 20000;
  std::memcpy(&bmp[18], &big, 4);
  std::memcpy(&bmp[22], &big, 4);
  EXPECT_EQ(content::decode_image(bmp.data(), bmp.size(), img, nullptr, &detail), Error::ImageTooLarge);
  // A truncated PNG.
  std::vector<uint8_t> png;
  stbi_write_png_to_func(
      [](void* ctx, void* d, int n) {
        auto* v = static_cast<std::vector<uint8_t>*>(ctx);
        v->insert(v->end(), static_cast<uint8_t*>(d), static_cast<uint8_t*>(d) + n);
      },
      &png, 1, 1, 3, rgb, 3);
  EXPECT_EQ(content::decode_image(png.data(), png.size() / 2, img, nullptr, &detail),
            Error::ImageDecodeFailed);
  // fuzz_image's find: a 26-byte PNG (a header, no data) claiming 16136 x 12296 RGBA texels
  // made the 3 GB float image before the data failed to decode. Now over the texel limit;
  // and the same header claiming 600 x 600 fails to decode without any C++ allocation (the
  // float image is made only once the data has decoded).
  uint8_t header[] = {0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49,
                      0x48, 0x44, 0x52, 0x00, 0x00, 0x3f, 0x08, 0x00, 0x00, 0x30, 0x08, 0x08, 0x06};
  EXPECT_EQ(content::decode_image(header, sizeof header, img, nullptr, &detail), Error::ImageTooLarge);
  header[18] = header[22] = 0x02;  // 0x0258 = 600
  header[19] = header[23] = 0x58;
  triage::test::AllocCounter::start();
  const Error e = content::decode_image(header, sizeof header, img, nullptr, nullptr);
  triage::test::AllocCounter::stop();
  EXPECT_EQ(e, Error::ImageDecodeFailed);
  EXPECT_EQ(triage::test::AllocCounter::new_count(), 0u) << "allocated before the data decoded";
  // stb_image decodes BMP and TGA past their end as zeros (a 1 KB BMP claiming 16000 x 12000
  // cost 3.7 GB and 13 s): 8000 x 4000 texels in 1 KB is refused from the header.
  std::vector<uint8_t> trunc = bmp;
  const int32_t w = 8000, h = 4000;
  std::memcpy(&trunc[18], &w, 4);
  std::memcpy(&trunc[22], &h, 4);
  trunc.resize(1024, 0x10);
  EXPECT_EQ(content::decode_image(trunc.data(), trunc.size(), img, nullptr, &detail),
            Error::ImageDecodeFailed);
  EXPECT_NE(detail.find("truncated or corrupt"), std::string::npos) << detail;
  // fuzz_image's find: a PNG chunk claiming more bytes than the file holds (stb_image grew its
  // buffer to the claim, 2 GB, before reading). Refused from the chunk walk.
  std::vector<uint8_t> claim = png;
  const size_t idat = 33;  // signature 8 + IHDR 25: the first IDAT
  ASSERT_EQ(std::memcmp(&claim[idat + 4], "IDAT", 4), 0);
  claim[idat] = 0x5b;
  EXPECT_EQ(content::decode_image(claim.data(), claim.size(), img, nullptr, &detail),
            Error::ImageDecodeFailed);
  EXPECT_NE(detail.find("PNG chunk at byte 33 claims"), std::string::npos) << detail;
  // The intact PNG still decodes.
  EXPECT_EQ(content::decode_image(png.data(), png.size(), img, nullptr, &detail), Error::Ok);
  // More texels than the cook keeps (2^26), each side within 16384.
  const int32_t wide = 16384, tall = 8192;
  std::memcpy(&bmp[18], &wide, 4);
  std::memcpy(&bmp[22], &tall, 4);
  EXPECT_EQ(content::decode_image(bmp.data(), bmp.size(), img, nullptr, &detail), Error::ImageTooLarge);
  EXPECT_NE(detail.find("limit of 67108864"), std::string::npos) << detail;
}

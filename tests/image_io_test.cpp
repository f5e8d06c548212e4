// Tests for src/image/image_io.cpp: sRGB transfer function, PNG/EXR/PFM round trips, atomic writes.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

#include <cmath>
#include <filesystem>
#include <string>

#include "image/image.h"
#include "support.h"

namespace fs = std::filesystem;
using phongref::Image;
using phongref::srgb_decode;
using phongref::srgb_decode_8bit;
using phongref::srgb_encode;
using phongref::srgb_encode_8bit;

namespace {

// Closed form of IEC 61966-2-1 in double, written independently of the code under test.
double srgb_encode_ref(double l) { return l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1 / 2.4) - 0.055; }

// A float result of a double closed form: half an ulp of float at 1.0 is 6e-8; allow two float
// ulps (the rounding of the input and of the output).
constexpr double kFloatTol = 2.4e-7;

int files_in(const std::string& dir) {
    int n = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
    return n;
}

Image ramp(int w, int h, int c, float lo, float hi) {
    Image im(w, h, c);
    for (size_t i = 0; i < im.size(); ++i) im.data()[i] = lo + (hi - lo) * float(i) / float(im.size() - 1);
    return im;
}

}  // namespace

TEST(Srgb, KnownPoints) {
    using phongref::srgb_decode;
    using phongref::srgb_encode;
    EXPECT_EQ(srgb_encode(0.0f), 0.0f);
    EXPECT_NEAR(srgb_encode(1.0f), 1.0, kFloatTol);
    // 0.5 -> 1.055 * 0.5^(1/2.4) - 0.055, evaluated to 16 digits.
    EXPECT_NEAR(srgb_encode(0.5f), 0.7353569830524495, kFloatTol);
    // At the break point both segments give 12.92 * 0.0031308 = 0.040449936.
    EXPECT_NEAR(srgb_encode(0.0031308f), 0.040449936, kFloatTol);
    EXPECT_NEAR(srgb_encode(0.001f), 0.01292, kFloatTol);  // linear segment: 12.92 * 0.001
    EXPECT_NEAR(srgb_encode(0.18f), srgb_encode_ref(0.18), kFloatTol);
    EXPECT_NEAR(srgb_decode(0.7353569830524495f), 0.5, kFloatTol);
    EXPECT_NEAR(srgb_decode(0.04045f), 0.04045 / 12.92, kFloatTol);
    EXPECT_NEAR(srgb_decode(0.5f), std::pow((0.5 + 0.055) / 1.055, 2.4), kFloatTol);
    // Round trip over [0,1]; the curve's slope is at most 12.92, so an input rounding of a few
    // float ulps may grow to ~13 ulps: 1e-6 covers it.
    constexpr double kRoundTripTol = 1e-6;
    for (int i = 0; i <= 1000; ++i) {
        const float l = float(i) / 1000.0f;
        EXPECT_NEAR(srgb_decode(srgb_encode(l)), l, kRoundTripTol) << "l = " << l;
        EXPECT_NEAR(srgb_encode(l), srgb_encode_ref(l), kFloatTol) << "l = " << l;
    }
}

// The table-driven 8-bit code is the closed form's code for every float tried: both sides of
// every step (the float below and at each threshold found by the closed form itself), random
// values, and the edge cases NaN, infinities, negatives and values above 1.
TEST(Srgb, EightBitCodeByTableIsTheClosedFormsCode) {
    auto closed = [](float v) {
        const float e = srgb_encode(v);
        return int(std::lround(std::isnan(e) ? 0.0 : std::clamp(double(e), 0.0, 1.0) * 255));
    };
    uint32_t state = 12345;
    for (int i = 0; i < 200000; ++i) {
        state = state * 1664525u + 1013904223u;
        const float v = float(state >> 8) / float(1 << 24) * 1.2f - 0.1f;
        ASSERT_EQ(srgb_encode_8bit(v), closed(v)) << v;
    }
    for (int k = 0; k < 255; ++k) {
        // Where the closed form's code steps from k to k + 1, by bisection on floats.
        float lo = 0, hi = 1;
        while (std::nextafter(lo, 2.0f) < hi) {
            const float mid = lo + (hi - lo) / 2;
            if (mid <= lo || mid >= hi) break;
            (closed(mid) <= k ? lo : hi) = mid;
        }
        EXPECT_EQ(srgb_encode_8bit(lo), closed(lo)) << k;
        EXPECT_EQ(srgb_encode_8bit(hi), closed(hi)) << k;
        EXPECT_EQ(srgb_decode_8bit(k), srgb_decode(float(k) / 255)) << k;
    }
    for (float v : {NAN, INFINITY, -INFINITY, -1.0f, 0.0f, 1.0f, 2.0f}) EXPECT_EQ(srgb_encode_8bit(v), closed(v)) << v;
}

TEST(ImageIo, ExrKeepsExactFloats) {
    const std::string dir = phongref::test::make_temp_dir("exr");
    for (int channels : {1, 2, 3, 4, 5, 12}) {
        Image im = ramp(7, 5, channels, -3.5f, 1234.25f);
        im.at(0, 0, 0) = 1e-30f;                 // tiny values survive in float, not in half
        im.at(1, 0, 0) = 0.1f;                   // not representable in half
        im.at(2, 0, 0) = 65504.0f * 4;           // beyond half's range
        const std::string path = dir + "/im" + std::to_string(channels) + ".exr";
        auto w = phongref::write_image(path, im);
        ASSERT_TRUE(w) << w.error().message;
        auto r = phongref::read_image(path);
        ASSERT_TRUE(r) << r.error().message;
        EXPECT_EQ(r->width(), 7);
        EXPECT_EQ(r->height(), 5);
        ASSERT_EQ(r->channels(), channels);
        // Bit-exact: EXR FLOAT with lossless compression, no conversion anywhere.
        for (size_t i = 0; i < im.size(); ++i)
            ASSERT_EQ(r->data()[i], im.data()[i]) << "channels " << channels << " index " << i;
    }
}

// A three-channel EXR as phongref writes its renders (and phongref-gl a student's drawing) is read
// by OpenEXR directly, not through OpenImageIO: the same floats to the bit, NaN, infinities, -0
// and subnormals included (a shader's NaN is graded as the problem it is), and the same file
// description the grader checks (format, size, channels, 32-bit float).
TEST(ImageIo, RenderLayoutExrReadsEveryBitAndItsDescription) {
    const std::string dir = phongref::test::make_temp_dir("exrplain");
    Image im = ramp(9, 4, 3, -2.0f, 3.0f);
    im.at(0, 0, 0) = std::nanf("");
    im.at(1, 0, 1) = INFINITY;
    im.at(2, 0, 2) = -INFINITY;
    im.at(3, 0, 0) = -0.0f;
    im.at(4, 0, 1) = 1e-41f;  // subnormal in float
    const std::string path = dir + "/total.exr";
    ASSERT_TRUE(phongref::write_image(path, im));
    phongref::ImageFileInfo info;
    auto r = phongref::read_image(path, false, &info);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->width(), 9);
    ASSERT_EQ(r->height(), 4);
    ASSERT_EQ(r->channels(), 3);
    for (size_t i = 0; i < im.size(); ++i)
        ASSERT_EQ(std::bit_cast<uint32_t>(r->data()[i]), std::bit_cast<uint32_t>(im.data()[i])) << "index " << i;
    EXPECT_EQ(info.format, "openexr");
    EXPECT_EQ(info.width, 9);
    EXPECT_EQ(info.height, 4);
    EXPECT_EQ(info.channels, 3);
    EXPECT_EQ(info.bits, 32);
    EXPECT_TRUE(info.is_float);
    EXPECT_FALSE(info.too_large);
    // Larger than the caller's pixel limit: refused from the header, and said so.
    phongref::ImageFileInfo small;
    auto refused = phongref::read_image(path, false, &small, 35);
    ASSERT_FALSE(refused);
    EXPECT_TRUE(small.too_large);
    EXPECT_EQ(refused.error().message.rfind(path + ": ", 0), 0u) << refused.error().message;
}

// A render-layout EXR cut short in its pixels is an error of one line naming the file, never a
// partial image (the fast path declines it, and OpenImageIO's reader says why).
TEST(ImageIo, TruncatedRenderLayoutExrIsOneLineError) {
    const std::string dir = phongref::test::make_temp_dir("exrcut");
    const std::string path = dir + "/total.exr";
    ASSERT_TRUE(phongref::write_image(path, ramp(16, 16, 3, 0.0f, 1.0f)));
    // 16 x 16 x 3 floats are 3 KiB of the file: cutting 1 KiB off its end leaves the header and
    // the offset table whole and a third of the pixels missing.
    fs::resize_file(path, fs::file_size(path) - 1024);
    auto r = phongref::read_image(path);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().message.rfind(path + ": ", 0), 0u) << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << r.error().message;
}

TEST(ImageIo, PfmKeepsExactFloats) {
    const std::string dir = phongref::test::make_temp_dir("pfm");
    for (int channels : {1, 3}) {
        // A ramp is different in every row, so a lost bottom-to-top flip shows.
        Image im = ramp(6, 4, channels, -2.0f, 7.5f);
        const std::string path = dir + "/a" + std::to_string(channels) + ".pfm";
        auto w = phongref::write_image(path, im);
        ASSERT_TRUE(w) << w.error().message;
        auto r = phongref::read_image(path);
        ASSERT_TRUE(r) << r.error().message;
        EXPECT_EQ(*r, im) << "channels " << channels;  // PFM stores raw 32-bit floats
    }
    EXPECT_FALSE(phongref::write_image(dir + "/b.pfm", Image(2, 2, 4)));  // PFM holds 1 or 3 channels
}

TEST(ImageIo, Png16LinearRoundTrip) {
    const std::string dir = phongref::test::make_temp_dir("png16");
    Image im = ramp(16, 8, 3, 0.0f, 1.0f);
    auto w = phongref::write_image(dir + "/a.png", im, /*png16=*/true);
    ASSERT_TRUE(w) << w.error().message;
    auto r = phongref::read_image(dir + "/a.png");
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_TRUE(r->width() == 16 && r->height() == 8 && r->channels() == 3);
    // Quantisation rounds the encoded value to half a 16-bit code (0.5/65535); decoding scales
    // that by the decode slope, largest at e = 1: 2.4 / 1.055 * ((1 + 0.055) / 1.055)^1.4 = 2.27,
    // rounded up to 2.4. Plus 1e-6 for float rounding in encode and decode.
    constexpr double kTol = 2.4 * 0.5 / 65535 + 1e-6;
    for (size_t i = 0; i < im.size(); ++i) ASSERT_NEAR(r->data()[i], im.data()[i], kTol) << "index " << i;

    // Read as linear (POV-Ray's File_Gamma=1 case): the raw code / 65535 is the encoded value.
    auto raw = phongref::read_image(dir + "/a.png", /*linear_png=*/true);
    ASSERT_TRUE(raw);
    constexpr double kHalfCode16 = 0.5 / 65535 + 1e-7;  // half a 16-bit step, plus float rounding
    for (size_t i = 0; i < im.size(); ++i)
        ASSERT_NEAR(raw->data()[i], phongref::srgb_encode(im.data()[i]), kHalfCode16) << "index " << i;
}

TEST(ImageIo, Png16LinearFileRoundTrip) {
    // A linear PNG (what POV-Ray writes) read with linear_png: the value is code / 65535 within
    // half a code. Made by writing the sRGB-decoded values so that the file holds v itself.
    const std::string dir = phongref::test::make_temp_dir("png16lin");
    Image v = ramp(32, 4, 1, 0.0f, 1.0f);
    Image pre = v;
    for (size_t i = 0; i < pre.size(); ++i) pre.data()[i] = phongref::srgb_decode(v.data()[i]);
    ASSERT_TRUE(phongref::write_image(dir + "/lin.png", pre, true));
    auto r = phongref::read_image(dir + "/lin.png", true);
    ASSERT_TRUE(r) << r.error().message;
    // Half of 1/65535, plus 1e-6 for the float decode/encode pair before quantisation.
    constexpr double kTol = 0.5 / 65535 + 1e-6;
    for (size_t i = 0; i < v.size(); ++i) ASSERT_NEAR(r->data()[i], v.data()[i], kTol) << "index " << i;
}

TEST(ImageIo, Png8ClampsAndQuantises) {
    const std::string dir = phongref::test::make_temp_dir("png8");
    Image im(4, 1, 1);
    im.at(0, 0) = -0.5f;
    im.at(1, 0) = 0.5f;
    im.at(2, 0) = 1.0f;
    im.at(3, 0) = 7.0f;
    ASSERT_TRUE(phongref::write_image(dir + "/a.png", im));
    auto r = phongref::read_image(dir + "/a.png", /*linear_png=*/true);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->channels(), 1);
    EXPECT_EQ(r->at(0, 0), 0.0f);                 // clamped below
    EXPECT_EQ(r->at(1, 0), 188.0f / 255.0f);      // round(0.7353569830524495 * 255) = round(187.52) = 188
    EXPECT_EQ(r->at(2, 0), 1.0f);
    EXPECT_EQ(r->at(3, 0), 1.0f);                 // clamped above
}

// An 8-bit PNG of many rows (the writer quantises one row at a time): every sample of every row
// is its own value's code, round(255 * encode(v)), by the closed form above.
TEST(ImageIo, Png8EveryRowHoldsItsOwnCodes) {
    const std::string dir = phongref::test::make_temp_dir("png8rows");
    Image im = ramp(37, 23, 3, -0.1f, 1.1f);
    ASSERT_TRUE(phongref::write_image(dir + "/a.png", im));
    auto r = phongref::read_image(dir + "/a.png", /*linear_png=*/true);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_TRUE(r->width() == 37 && r->height() == 23 && r->channels() == 3);
    for (size_t i = 0; i < im.size(); ++i) {
        const double e = std::clamp(srgb_encode_ref(std::clamp(double(im.data()[i]), 0.0, 1.0)), 0.0, 1.0);
        // Half a code from rounding, plus 1e-3 of a code for the float encode against the double
        // closed form (a value within that of a half-code boundary may round either way).
        ASSERT_NEAR(double(r->data()[i]) * 255, e * 255, 0.5 + 1e-3) << "index " << i;
    }
}

// A palette PNG reads back (through libpng's expansion to RGB) as its palette's codes at each
// pixel's index, decoded from sRGB; wrong sizes and indices past the palette are refused and
// leave no file.
TEST(ImageIo, PalettePngReadsBackAsItsColours) {
    const std::string dir = phongref::test::make_temp_dir("palette");
    const std::vector<std::array<uint8_t, 3>> palette = {{0, 0, 0}, {255, 0, 10}, {17, 200, 255}};
    const std::vector<uint8_t> indices = {0, 1, 2, 2, 1, 0};  // 3 x 2
    ASSERT_TRUE(phongref::write_palette_png(dir + "/p.png", 3, 2, indices, palette));
    auto r = phongref::read_image(dir + "/p.png", /*linear_png=*/true);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->width(), 3);
    ASSERT_EQ(r->height(), 2);
    ASSERT_EQ(r->channels(), 3);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 3; ++x)
            for (int c = 0; c < 3; ++c)
                EXPECT_EQ(r->at(x, y, c), palette[indices[size_t(y * 3 + x)]][size_t(c)] / 255.0f) << x << "," << y << "," << c;
    EXPECT_FALSE(phongref::write_palette_png(dir + "/short.png", 3, 3, indices, palette));
    EXPECT_FALSE(phongref::write_palette_png(dir + "/index.png", 3, 2, {0, 1, 2, 3, 0, 0}, palette));
    EXPECT_FALSE(fs::exists(dir + "/short.png"));
    EXPECT_FALSE(fs::exists(dir + "/index.png"));
}

// Large buffers freed by a thread are handed to its next allocation of the same size
// (huge_pages.h): an image constructed with a fill value must still hold that value everywhere,
// whatever the block held before.
TEST(ImageIo, ReusedLargeBuffersKeepTheirFill) {
    // Destroyed at exit, after the main thread's block cache: it must then be freed, not cached
    // in a cache that no longer exists (ctest reports the abort of a process that did that).
    static const Image kept_until_exit(1024, 1024, 3);
    EXPECT_EQ(kept_until_exit.at(1023, 1023, 2), 0.0f);
    for (int round = 0; round < 3; ++round) {
        {
            Image dirty = Image::uninitialized(1024, 1024, 3);  // 12 MB, above the 2 MiB huge page
            std::fill(dirty.data(), dirty.data() + dirty.size(), 7.0f);
        }
        const Image clean(1024, 1024, 3);
        EXPECT_EQ(std::count(clean.data(), clean.data() + clean.size(), 0.0f), std::ptrdiff_t(clean.size()));
        const Image half(1024, 1024, 3, 0.5f);
        EXPECT_EQ(std::count(half.data(), half.data() + half.size(), 0.5f), std::ptrdiff_t(half.size()));
    }
}

TEST(ImageIo, PngAlphaIsLinearAndUnassociated) {
    const std::string dir = phongref::test::make_temp_dir("pngalpha");
    Image im(2, 1, 4);
    for (int c = 0; c < 3; ++c) im.at(0, 0, c) = 0.5f;
    im.at(0, 0, 3) = 0.25f;  // colour must not be divided or multiplied by alpha
    im.at(1, 0, 3) = 1.0f;
    ASSERT_TRUE(phongref::write_image(dir + "/a.png", im, true));
    auto r = phongref::read_image(dir + "/a.png");
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->channels(), 4);
    constexpr double kTol = 2.4 * 0.5 / 65535 + 1e-6;  // as in Png16LinearRoundTrip
    EXPECT_NEAR(r->at(0, 0, 0), 0.5, kTol);
    EXPECT_NEAR(r->at(0, 0, 3), 0.25, 0.5 / 65535 + 1e-7);  // alpha: raw code, half a 16-bit step

    Image ga(3, 1, 2, 0.5f);  // grey + alpha, written as is
    ASSERT_TRUE(phongref::write_image(dir + "/ga.png", ga));
    auto rg = phongref::read_image(dir + "/ga.png");
    ASSERT_TRUE(rg) << rg.error().message;
    EXPECT_EQ(rg->channels(), 2);
    // 8-bit: half a code (0.5/255) in encoded space, times the decode slope (<= 2.4).
    EXPECT_NEAR(rg->at(0, 0, 0), 0.5, 2.4 * 0.5 / 255);
    EXPECT_NEAR(rg->at(0, 0, 1), 0.5, 0.5 / 255 + 1e-7);
}

TEST(ImageIo, MissingFolderFailsAndLeavesNothing) {
    const std::string dir = phongref::test::make_temp_dir("missing");
    const std::string path = dir + "/no/such/folder/a.exr";
    auto w = phongref::write_image(path, Image(2, 2, 3, 0.5f));
    ASSERT_FALSE(w);
    const std::string& msg = w.error().message;
    EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << msg;  // "path: cause"
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;  // one line
    EXPECT_FALSE(fs::exists(path));
    EXPECT_EQ(files_in(dir), 0);
}

TEST(ImageIo, FailedRenameLeavesNoTempFile) {
    // The target name is an existing non-empty folder: the temporary file is written fine, the
    // rename onto the folder fails, and the temporary file must be gone.
    const std::string dir = phongref::test::make_temp_dir("rename");
    const std::string target = dir + "/taken.png";
    fs::create_directories(target + "/inside");
    auto w = phongref::write_image(target, Image(2, 2, 3, 0.5f));
    ASSERT_FALSE(w);
    EXPECT_EQ(w.error().message.rfind(target + ": ", 0), 0u) << w.error().message;
    EXPECT_EQ(files_in(dir), 1) << "only the folder itself should remain";
    EXPECT_TRUE(fs::is_directory(target));
}

TEST(ImageIo, RejectsWhatItCannotWrite) {
    const std::string dir = phongref::test::make_temp_dir("reject");
    EXPECT_FALSE(phongref::write_image(dir + "/a.bmp", Image(2, 2, 3)));  // unsupported extension
    EXPECT_FALSE(phongref::write_image(dir + "/a.png", Image(2, 2, 5)));  // PNG has at most 4 channels
    EXPECT_FALSE(phongref::write_image(dir + "/a.exr", Image()));         // empty image
    EXPECT_EQ(files_in(dir), 0);
}

TEST(ImageIo, OverwriteReplacesWholeFile) {
    const std::string dir = phongref::test::make_temp_dir("overwrite");
    const std::string path = dir + "/a.exr";
    ASSERT_TRUE(phongref::write_image(path, Image(64, 64, 4, 1.0f)));
    ASSERT_TRUE(phongref::write_image(path, Image(2, 3, 1, 0.25f)));
    auto r = phongref::read_image(path);
    ASSERT_TRUE(r);
    EXPECT_EQ(*r, Image(2, 3, 1, 0.25f));
    EXPECT_EQ(files_in(dir), 1);
}

TEST(ImageIo, ReadMissingFileIsOneLineError) {
    const std::string path = phongref::test::make_temp_dir("readmissing") + "/nothing.png";
    auto r = phongref::read_image(path);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().message.rfind(path + ": ", 0), 0u) << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << r.error().message;
}

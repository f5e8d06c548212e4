// A float image in linear light and its file I/O. Free functions over a plain type, in the
// spirit of OpenImageIO's ImageBufAlgo. Not for: rendering or comparison logic.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "base/huge_pages.h"
#include "base/error.h"

namespace phongref {

// Interleaved channels, row 0 at the top. The only invariant is pixels.size() == w*h*c.
class Image {
public:
    Image() = default;
    Image(int width, int height, int channels, float fill = 0.0f)
        : width_(width), height_(height), channels_(channels), pixels_(size_t(width) * height * channels, fill) {}
    // Pixels left unset, for a producer that writes every one of them.
    static Image uninitialized(int width, int height, int channels) {
        Image image;
        image.width_ = width;
        image.height_ = height;
        image.channels_ = channels;
        image.pixels_.resize(size_t(width) * height * channels);
        return image;
    }
    int width() const { return width_; }
    int height() const { return height_; }
    int channels() const { return channels_; }
    float& at(int x, int y, int c = 0) { return pixels_[(size_t(y) * width_ + x) * channels_ + c]; }
    float at(int x, int y, int c = 0) const { return pixels_[(size_t(y) * width_ + x) * channels_ + c]; }
    float* data() { return pixels_.data(); }
    const float* data() const { return pixels_.data(); }
    size_t size() const { return pixels_.size(); }
    friend bool operator==(const Image&, const Image&) = default;

private:
    int width_ = 0, height_ = 0, channels_ = 0;
    BigVector<float> pixels_;
};

// A path's extension, lower case (".png"): what write_image and read_image choose formats by.
std::string lower_extension(const std::string& path);
// Writes by extension: .png is sRGB-encoded, clamped to [0,1], 8 bits (16 with png16=true);
// .exr keeps linear float values unclamped; .pfm likewise. The file appears complete or not at
// all (written to a temporary name in the same folder, then renamed).
Expected<bool> write_image(const std::string& path, const Image& image, bool png16 = false);
// An 8-bit palette PNG: per pixel (row 0 at the top) an index into at most 256 colours, given as
// 8-bit sRGB codes, written as write_image writes (complete or not at all). A third of an RGB
// PNG's bytes to compress: the grader writes a heat map per image this way.
Expected<bool> write_palette_png(const std::string& path, int width, int height, const std::vector<uint8_t>& indices,
                                 const std::vector<std::array<uint8_t, 3>>& palette);
// Reads any format OpenImageIO knows, as float. PNG/JPEG data are assumed sRGB-encoded and are
// decoded to linear unless linear_png is set (POV-Ray with File_Gamma=1 writes linear PNG).
Expected<Image> read_image(const std::string& path, bool linear_png = false);
// What a file held, as read_image found it.
struct ImageFileInfo {
    std::string format;  // OpenImageIO's name: "png", "openexr", ...
    int width = 0, height = 0, channels = 0;
    int bits = 0;        // per channel: 8, 16, 32 ...
    bool is_float = false;
    bool too_large = false;  // refused from the header: more than max_pixels
};
// The same, describing the file in info, and refusing from its header an image of more than
// max_pixels before any pixel is decoded.
Expected<Image> read_image(const std::string& path, bool linear_png, ImageFileInfo* info,
                           int64_t max_pixels = int64_t(1) << 26);

float srgb_encode(float linear);  // IEC 61966-2-1
float srgb_decode(float encoded);
// The 8-bit sRGB code of a linear value, as a PNG written by write_image holds it
// (round(255 * srgb_encode(clamp(v, 0, 1)))), and the linear value of a code; both by table.
int srgb_encode_8bit(float linear);
float srgb_decode_8bit(int code);

}  // namespace phongref

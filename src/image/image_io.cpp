// Image file I/O: PNG (sRGB-encoded integers, libpng), EXR (linear float, OpenEXR) and PFM
// written here; any format read through OpenImageIO, loaded as a module on first read
// (image/oiio/oiio_read.cpp says why). Not for: colour management beyond the sRGB transfer
// function, or any comparison logic.
#include <dlfcn.h>
#include <unistd.h>
#include <png.h>
#include <zlib.h>

#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfVersion.h>
#include <csetjmp>
#include <functional>
#include <cstdio>
#include <mutex>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "image/image.h"
#include "base/read_file.h"
#include "base/text_file.h"

namespace phongref {

namespace fs = std::filesystem;

// IEC 61966-2-1:1999 (sRGB), section 5.2, with the published constants: linear segment below
// 0.0031308 (slope 12.92), otherwise 1.055 * L^(1/2.4) - 0.055. Computed in double so that the
// float result is the correctly rounded value of the closed form.
float srgb_encode(float linear) {
    const double l = linear;
    if (!(l > 0.0031308)) return float(12.92 * l);  // also passes NaN and negatives through linearly
    return float(1.055 * std::pow(l, 1.0 / 2.4) - 0.055);
}

// Inverse of srgb_encode: the break point 0.04045 = 12.92 * 0.0031308 (rounded, as in the standard).
float srgb_decode(float encoded) {
    const double e = encoded;
    if (!(e > 0.04045)) return float(e / 12.92);
    return float(std::pow((e + 0.055) / 1.055, 2.4));
}

namespace {

// The 8-bit code quantise_png gives a linear value, lround(clamp(srgb_encode(v)) * 255), found
// by binary search among the 255 linear values where the code steps up: each threshold is the
// smallest float with the higher code, bisected once per process against that very expression,
// so the result is the same code for every float without a pow per channel.
struct Srgb8 {
    float up[255];      // up[k]: smallest float whose code is k + 1
    float decoded[256]; // srgb_decode(k / 255)
    // The code of the smallest float of each bucket of floats sharing their top 16 bits (sign,
    // exponent, 7 mantissa bits: 1/128 of an octave), from 2^-20 up to 1; a value's code is then
    // at most a few steps above its bucket's.
    static constexpr uint32_t kFirstBucket = 0x3580;  // 2^-20 >> 16 (below it every code is 0)
    static constexpr uint32_t kLastBucket = 0x3F80;   // 1.0f >> 16
    uint8_t bucket_code[kLastBucket - kFirstBucket + 1];
    // The code of linear, the same as slow_code(linear) for every float.
    int code(float linear) const {
        if (!(linear > 0x1p-20f)) return 0;  // NaN, negatives and values far below the first step
        if (linear >= 1.0f) return 255;
        int c = bucket_code[(std::bit_cast<uint32_t>(linear) >> 16) - kFirstBucket];
        // The first step without a branch (a bucket, 1/128 of an octave, spans less than one
        // code, so this is almost always the last): the loop's unpredictable exit cost more than
        // the table look-ups.
        c += c < 255 && linear >= up[std::min(c, 254)];
        while (c < 255 && linear >= up[c]) ++c;
        return c;
    }
    static int slow_code(float v) {
        const float e = srgb_encode(v);
        const double c = std::isnan(e) ? 0.0 : std::clamp(double(e), 0.0, 1.0);
        return int(std::lround(c * 255));
    }
    Srgb8() {
        for (int k = 0; k < 255; ++k) {
            float lo = 0, hi = 1;  // slow_code(lo) <= k < slow_code(hi)
            while (std::nextafter(lo, 2.0f) < hi) {
                const float mid = lo + (hi - lo) / 2;
                if (mid <= lo || mid >= hi) break;
                (slow_code(mid) <= k ? lo : hi) = mid;
            }
            up[k] = hi;
        }
        for (int k = 0; k < 256; ++k) decoded[k] = srgb_decode(float(k) / 255);
        for (uint32_t b = kFirstBucket; b <= kLastBucket; ++b)
            bucket_code[b - kFirstBucket] = uint8_t(std::upper_bound(up, up + 255, std::bit_cast<float>(b << 16)) - up);
    }
};
const Srgb8& srgb8() {
    static const Srgb8 table;
    return table;
}


// PNG's alpha is linear coverage (PNG spec 1.2, section 12.2: gamma does not apply to alpha), so
// only the colour channels go through the sRGB curve: with 2 channels the second is alpha, with
// 4 the fourth.
bool is_alpha_channel(int c, int channels) { return (channels == 2 && c == 1) || (channels == 4 && c == 3); }

// OpenEXR stores channels sorted by name and OIIO reorders only the names it knows (R G B A Y),
// so generic names are zero-padded to sort in their original order.
std::vector<std::string> exr_channel_names(int channels) {
    if (channels == 1) return {"Y"};
    if (channels == 3) return {"R", "G", "B"};
    if (channels == 4) return {"R", "G", "B", "A"};
    const int digits = int(std::to_string(channels - 1).size());
    std::vector<std::string> names;
    for (int c = 0; c < channels; ++c) {
        std::string n = std::to_string(c);
        std::string name = "C";
        name.append(size_t(digits) - n.size(), '0');
        name += n;
        names.push_back(name);
    }
    return names;
}


// Quantises samples [first, first + count) of the image to an unsigned integer code, rounding to
// nearest: a value v in [0,1] becomes round(v * max_code). NaN becomes 0 (clamping cannot order
// it). One row at a time: a whole 1080p image's codes (6 MB) would cost ~1500 first-touch page
// faults per process, more than encoding them (bench/README.md, "The whole process").
template <class T>
void quantise_png(const Image& image, double max_code, size_t first, size_t count, T* out) {
    const int ch = image.channels();
    const float* in = image.data() + first;
    bool alpha[4] = {};
    for (int c = 0; c < ch && c < 4; ++c) alpha[c] = is_alpha_channel(c, ch);
    // The table and the channel counted along, not looked up and divided per sample: the 8-bit
    // 1080p image is 6.2M samples, and that took a fifth of the whole process's CPU time.
    const Srgb8& table = srgb8();
    int c = int(first % size_t(ch));
    for (size_t j = 0; j < count; ++j) {
        float v = in[j];
        const bool is_alpha = alpha[c];
        if (++c == ch) c = 0;
        if (max_code == 255 && !is_alpha) {
            out[j] = T(table.code(v));
            continue;
        }
        if (!is_alpha) v = srgb_encode(v);
        double clamped = std::isnan(v) ? 0.0 : std::clamp(double(v), 0.0, 1.0);
        out[j] = T(std::lround(clamped * max_code));
    }
}

// Portable FloatMap (https://pauldebevec.com/Research/HDR/PFM/): "PF" (3 channels) or "Pf"
// (1), width height, a scale whose sign gives the byte order (negative: little-endian), then
// raw 32-bit floats with the BOTTOM row first.
bool write_pfm(const fs::path& path, const Image& image, std::string& cause) {
    std::ofstream f(path, std::ios::binary);
    if (!f) {
        cause = "cannot create file: " + std::string(std::strerror(errno));
        return false;
    }
    const bool little = std::endian::native == std::endian::little;
    f << (image.channels() == 3 ? "PF" : "Pf") << '\n'
      << image.width() << ' ' << image.height() << '\n'
      << (little ? "-1.0" : "1.0") << '\n';
    const size_t row_floats = size_t(image.width()) * image.channels();
    for (int y = image.height() - 1; y >= 0; --y)
        f.write(reinterpret_cast<const char*>(image.data() + size_t(y) * row_floats),
                std::streamsize(row_floats * sizeof(float)));
    f.close();
    if (!f) {
        cause = "write failed: " + std::string(std::strerror(errno));
        return false;
    }
    return true;
}

// libpng's own error and warning handlers print to stderr (a second line beside the command's
// one), and its default fwrite-based writer turns ENOSPC into a bare "Write Error": these
// capture the message instead, write and flush with their errors checked, and keep errno's cause
// so the one-line error says why.
// libpng's error callbacks must not throw (they run inside libpng's C frames and end in longjmp),
// so its message is copied into a fixed buffer rather than a std::string.
constexpr size_t kPngMessageBytes = 256;
void copy_png_message(char (&to)[kPngMessageBytes], png_const_charp message) {
    std::snprintf(to, kPngMessageBytes, "%s", message ? message : "unknown libpng error");
}
struct PngWriteState {
    FILE* file = nullptr;
    int write_errno = 0;    // the errno of a failed fwrite/fflush, 0 if none failed
    char message[kPngMessageBytes] = "";  // libpng's error text, when it stopped
};
void png_write_error(png_structp png, png_const_charp message) {
    copy_png_message(static_cast<PngWriteState*>(png_get_error_ptr(png))->message, message);
    longjmp(png_jmpbuf(png), 1);
}
void png_write_warning(png_structp, png_const_charp) {}  // nothing libpng warns about on write changes the file
void png_write_bytes(png_structp png, png_bytep data, size_t length) {
    auto* state = static_cast<PngWriteState*>(png_get_io_ptr(png));
    if (std::fwrite(data, 1, length, state->file) != length) {
        state->write_errno = errno != 0 ? errno : EIO;
        png_error(png, "write failed");
    }
}
void png_flush_bytes(png_structp png) {
    auto* state = static_cast<PngWriteState*>(png_get_io_ptr(png));
    if (std::fflush(state->file) != 0) {
        state->write_errno = errno != 0 ? errno : EIO;
        png_error(png, "flush failed");
    }
}
std::string png_write_cause(const PngWriteState& state) {
    if (state.write_errno != 0) return std::string("cannot write: ") + std::strerror(state.write_errno);
    return std::string("libpng cannot write the file: ") + state.message;
}
// The end of a write: what stdio still buffers reaches the file, and its errors are the cause.
bool finish_png_file(FILE* f, std::string& cause) {
    errno = 0;
    const bool flushed = std::fflush(f) == 0 && !std::ferror(f);
    const int flush_errno = errno;
    if (std::fclose(f) != 0 || !flushed) {
        cause = std::string("cannot finish writing: ") + std::strerror(!flushed && flush_errno != 0 ? flush_errno : errno != 0 ? errno : EIO);
        return false;
    }
    return true;
}

// What one PNG file holds: its header fields, its palette (colour type 3) and its rows, each
// already in the file's sample layout.
struct PngLayout {
    int width = 0, height = 0, depth = 8, colour_type = PNG_COLOR_TYPE_RGB;
    int filter = PNG_FILTER_SUB;
    bool swap16 = false;  // 16-bit samples in host order, little-endian: libpng swaps them
    std::vector<png_color> palette;
    std::vector<png_const_bytep> rows;
    // Instead of rows: row y's samples, made when libpng asks for them (the caller's state, so
    // that nothing with a destructor lives between setjmp and longjmp).
    const std::function<png_const_bytep(int y)>* make_row = nullptr;
};

// The libpng part of writing, apart from everything with a destructor: libpng reports errors by
// longjmp back to the setjmp here, and a local object modified after setjmp would be
// indeterminate there (C11 7.13.2.1); the state its callbacks write is the caller's. False:
// libpng failed (state says why), or could not start (`started` false: out of memory).
bool encode_png(PngWriteState& state, const PngLayout& layout, bool& started) {
    started = false;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, png_write_error, png_write_warning);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    started = true;
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    png_set_write_fn(png, &state, png_write_bytes, png_flush_bytes);
    png_set_IHDR(png, info, png_uint_32(layout.width), png_uint_32(layout.height), layout.depth, layout.colour_type,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (!layout.palette.empty()) png_set_PLTE(png, info, layout.palette.data(), int(layout.palette.size()));
    png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    // zlib level 1 and one filter, for speed: a class writes thousands of these. With the table
    // sRGB encoder, a 512 x 512 write went from 57 to 20 ms (bench/README.md, grading).
    png_set_compression_level(png, 1);
    // Run-length matches only (zlib's Z_RLE, RFC 1951 distance 1): on rendered images behind the
    // Sub filter it is both faster than level 1's hash chains and smaller (the 1080p benchmark
    // frame 209 KB against 277 KB, bench/README.md, "The whole process (issue 25)").
    png_set_compression_strategy(png, Z_RLE);
    png_set_filter(png, 0, layout.filter);  // one filter, not libpng's trial of all five per row
    png_write_info(png, info);
    if (layout.swap16) png_set_swap(png);
    if (layout.make_row)
        for (int y = 0; y < layout.height; ++y) png_write_row(png, (*layout.make_row)(y));
    else
        for (png_const_bytep row : layout.rows) png_write_row(png, row);
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return true;
}

// The file through libpng, tagged sRGB.
bool write_png_file(const fs::path& path, const PngLayout& layout, std::string& cause) {
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) {
        cause = std::string("cannot open for writing: ") + std::strerror(errno);
        return false;
    }
    PngWriteState state;
    state.file = f;
    bool started = false;
    if (!encode_png(state, layout, started)) {
        cause = started ? png_write_cause(state) : std::string("libpng cannot start a write (out of memory)");
        std::fclose(f);
        return false;
    }
    return finish_png_file(f, cause);
}

// PNG: 8 or 16 bits, grey, grey + alpha, RGB or RGBA.
bool write_png(const fs::path& path, const Image& image, bool png16, std::string& cause) {
    const int w = image.width(), h = image.height(), ch = image.channels();
    const size_t row_samples = size_t(w) * ch;
    std::vector<uint8_t> bytes8(png16 ? 0 : row_samples);
    std::vector<uint16_t> bytes16(png16 ? row_samples : 0);
    const std::function<png_const_bytep(int)> make_row = [&](int y) -> png_const_bytep {
        if (png16) {
            quantise_png<uint16_t>(image, 65535.0, size_t(y) * row_samples, row_samples, bytes16.data());
            return reinterpret_cast<png_const_bytep>(bytes16.data());
        }
        quantise_png<uint8_t>(image, 255.0, size_t(y) * row_samples, row_samples, bytes8.data());
        return bytes8.data();
    };
    static const int kColourType[5] = {0, PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
                                       PNG_COLOR_TYPE_RGB_ALPHA};
    PngLayout layout;
    layout.width = w, layout.height = h, layout.depth = png16 ? 16 : 8, layout.colour_type = kColourType[ch];
    layout.swap16 = png16 && std::endian::native == std::endian::little;  // PNG stores 16-bit samples big-endian
    layout.make_row = &make_row;
    return write_png_file(path, layout, cause);
}

// The palette variant: colour type 3, bit depth 8, one index a byte.
bool write_png_palette(const fs::path& path, int w, int h, const std::vector<uint8_t>& indices,
                       const std::vector<std::array<uint8_t, 3>>& palette, std::string& cause) {
    PngLayout layout;
    layout.width = w, layout.height = h, layout.colour_type = PNG_COLOR_TYPE_PALETTE;
    layout.filter = PNG_FILTER_NONE;  // palette indices: filters only scramble them (PNG 1.2, 12.8)
    for (const auto& p : palette) layout.palette.push_back({p[0], p[1], p[2]});
    for (int y = 0; y < h; ++y) layout.rows.push_back(indices.data() + size_t(y) * size_t(w));
    return write_png_file(path, layout, cause);
}

// EXR through OpenEXR: 32-bit FLOAT channels (half keeps 11 significant bits, too few for the
// comparisons' tolerances).
bool write_exr(const fs::path& path, const Image& image, std::string& cause) {
    const int w = image.width(), h = image.height(), ch = image.channels();
    try {
        Imf::Header header(w, h);
        // Uncompressed: zlib on 25 MB of float (1920x1080 RGB) costs 0.15-0.3 s here, more than
        // the whole render; `oiiotool in.exr --compression zip -o out.exr` recompresses.
        header.compression() = Imf::NO_COMPRESSION;
        const std::vector<std::string> names = exr_channel_names(ch);
        for (const std::string& name : names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
        Imf::FrameBuffer frame;
        char* base = reinterpret_cast<char*>(const_cast<float*>(image.data()));
        for (int c = 0; c < ch; ++c)
            frame.insert(names[c], Imf::Slice(Imf::FLOAT, base + sizeof(float) * c, sizeof(float) * ch,
                                              sizeof(float) * size_t(ch) * w));
        Imf::OutputFile file(path.c_str(), header);
        file.setFrameBuffer(frame);
        file.writePixels(h);
    } catch (const std::exception& e) {
        cause = e.what();
        for (char& c : cause)
            if (c == '\n' || c == '\r') c = ' ';
        return false;
    }
    return true;
}

// The OpenImageIO reader module, loaded once per process: first the path CMake built it at, then
// next to the running executable.
using OiioRead = bool (*)(const std::string&, int, int64_t, Image&, ImageFileInfo&, std::string&);

Expected<OiioRead> oiio_reader() {
    static std::once_flag once;
    static OiioRead read = nullptr;
    static std::string load_error;
    std::call_once(once, [] {
        std::vector<std::string> candidates = {PHONGREF_OIIO_MODULE};
        std::error_code ec;
        const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
        if (!ec) candidates.push_back((exe.parent_path() / fs::path(PHONGREF_OIIO_MODULE).filename()).string());
        for (const std::string& candidate : candidates) {
            void* handle = dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
            if (!handle) {
                load_error = dlerror();
                continue;
            }
            read = reinterpret_cast<OiioRead>(dlsym(handle, "phongref_oiio_read_image_v3"));
            if (read) return;
            load_error = candidate + ": no phongref_oiio_read_image_v3";
        }
    });
    if (!read) return Error{"cannot load the image reader module (OpenImageIO): " + load_error};
    return read;
}

}  // namespace

std::string lower_extension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
    return ext;
}

Expected<bool> write_image(const std::string& path, const Image& image, bool png16) {
    const std::string ext = lower_extension(path);
    std::string format;
    if (ext == ".png") format = "png";
    else if (ext == ".exr") format = "openexr";
    else if (ext == ".pfm") format = "pfm";
    else return Error{path + ": unsupported image extension '" + ext + "' (expected .png, .exr or .pfm)"};

    const int w = image.width(), h = image.height(), ch = image.channels();
    if (w <= 0 || h <= 0 || ch <= 0)
        return Error{path + ": cannot write an empty image (" + std::to_string(w) + "x" + std::to_string(h) + "x" +
                     std::to_string(ch) + ")"};
    if (format == "png" && ch > 4)
        return Error{path + ": PNG holds 1 to 4 channels, image has " + std::to_string(ch)};
    if (format == "pfm" && ch != 1 && ch != 3)
        return Error{path + ": PFM holds 1 or 3 channels, image has " + std::to_string(ch)};

    return write_file_atomically(path, [&](const std::string& temp, std::string& cause) {
        if (format == "pfm") return write_pfm(temp, image, cause);
        if (format == "png") return write_png(temp, image, png16, cause);
        return write_exr(temp, image, cause);
    });
}

Expected<bool> write_palette_png(const std::string& path, int width, int height, const std::vector<uint8_t>& indices,
                                 const std::vector<std::array<uint8_t, 3>>& palette) {
    if (lower_extension(path) != ".png") return Error{path + ": a palette image is written as .png"};
    if (width <= 0 || height <= 0 || indices.size() != size_t(width) * size_t(height))
        return Error{path + ": " + std::to_string(indices.size()) + " indices for a " + std::to_string(width) + "x" +
                     std::to_string(height) + " image"};
    if (palette.empty() || palette.size() > 256) return Error{path + ": a PNG palette holds 1 to 256 colours"};
    for (uint8_t k : indices)
        if (k >= palette.size()) return Error{path + ": index " + std::to_string(k) + " outside the palette"};
    return write_file_atomically(path, [&](const std::string& temp, std::string& cause) {
        return write_png_palette(temp, width, height, indices, palette, cause);
    });
}

Expected<Image> read_image(const std::string& path, bool linear_png) { return read_image(path, linear_png, nullptr); }

namespace {

// The largest image file read_image opens for a max_pixels limit: max_pixels pixels of RGBA
// float, uncompressed (16 bytes a pixel: an EXR as phongref writes it), and 64 MiB of headers
// and metadata. A file past it cannot hold an image within the limit worth decoding.
int64_t max_image_file_bytes(int64_t max_pixels) {
    constexpr int64_t kBytesPerPixel = 16, kHeaderBytes = int64_t(64) << 20;
    return max_pixels > (INT64_MAX - kHeaderBytes) / kBytesPerPixel ? INT64_MAX : max_pixels * kBytesPerPixel + kHeaderBytes;
}

// PNG through libpng directly: ~10x faster than OpenImageIO's float path for the 8-bit images a
// class hands in, and its own error messages. 1: read; 0: a PNG that cannot be read (cause);
// -1: not a PNG (the caller asks OpenImageIO).
struct PngErrors {
    char message[kPngMessageBytes] = "";
};
void png_error_to_string(png_structp png, png_const_charp message) {
    copy_png_message(static_cast<PngErrors*>(png_get_error_ptr(png))->message, message);
    longjmp(png_jmpbuf(png), 1);
}
void png_warning_ignored(png_structp, png_const_charp) {}

// What decode_png learnt of the file.
struct PngRead {
    bool header_read = false;
    png_uint_32 width = 0, height = 0;
    int depth = 8, channels = 0;
};

// The libpng part of reading, apart from everything with a destructor: libpng reports errors by
// longjmp back to the setjmp here, and a local object modified after setjmp would be
// indeterminate there (C11 7.13.2.1). The buffers it fills are the caller's, so none is.
// 1: read; 0: libpng failed (errors.message, empty when out of memory); 2: more than max_pixels.
int decode_png(FILE* f, int64_t max_pixels, PngErrors& errors, PngRead& read, std::vector<uint8_t>& pixels,
               std::vector<png_bytep>& rows) {
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &errors, png_error_to_string, png_warning_ignored);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info) {
        png_destroy_read_struct(&png, &info, nullptr);
        return 0;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_read_struct(&png, &info, nullptr);
        return 0;
    }
    png_init_io(png, f);
    png_set_sig_bytes(png, 8);
    png_read_info(png, info);
    read.width = png_get_image_width(png, info);
    read.height = png_get_image_height(png, info);
    read.depth = png_get_bit_depth(png, info);
    read.header_read = true;
    const int type = png_get_color_type(png, info);
    if (int64_t(read.width) * int64_t(read.height) > max_pixels) {
        png_destroy_read_struct(&png, &info, nullptr);
        return 2;
    }
    if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (type == PNG_COLOR_TYPE_GRAY && read.depth < 8) png_set_expand_gray_1_2_4_to_8(png);
    if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
    if (read.depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    read.channels = png_get_channels(png, info);
    const size_t row_bytes = png_get_rowbytes(png, info);
    try {
        pixels.resize(row_bytes * read.height);
        rows.resize(read.height);
    } catch (const std::bad_alloc&) {  // an image within the pixel limit the machine cannot hold
        png_destroy_read_struct(&png, &info, nullptr);
        return 0;
    }
    for (png_uint_32 y = 0; y < read.height; ++y) rows[y] = pixels.data() + y * row_bytes;
    png_read_image(png, rows.data());
    png_read_end(png, nullptr);
    png_destroy_read_struct(&png, &info, nullptr);
    return 1;
}

int read_png(FILE* f, int64_t max_pixels, bool linear_png, Image& image, ImageFileInfo& file, std::string& cause) {
    unsigned char head[24];
    const size_t got = std::fread(head, 1, 24, f);
    if (got < 8 || png_sig_cmp(head, 0, 8) != 0) return -1;
    // The size from the IHDR chunk (PNG 1.2, 11.2.2: the first chunk, width and height big-endian
    // at bytes 16 to 23), before libpng reads anything more: a file claiming 100000 x 100000 is
    // refused from its first 24 bytes, whatever follows them.
    if (got == 24 && std::memcmp(head + 12, "IHDR", 4) == 0) {
        auto be32 = [&](int at) { return uint32_t(head[at]) << 24 | uint32_t(head[at + 1]) << 16 | uint32_t(head[at + 2]) << 8 | head[at + 3]; };
        const uint32_t w = be32(16), h = be32(20);
        if (int64_t(w) * int64_t(h) > max_pixels) {
            file.format = "png";
            file.width = int(std::min<uint32_t>(w, INT32_MAX));
            file.height = int(std::min<uint32_t>(h, INT32_MAX));
            file.too_large = true;
            cause = "the image is " + std::to_string(w) + "x" + std::to_string(h) + ", more than the limit of " +
                    std::to_string(max_pixels) + " pixels";
            return 0;
        }
    }
    if (std::fseek(f, 8, SEEK_SET) != 0) return -1;
    PngErrors errors;
    PngRead read;
    std::vector<uint8_t> pixels;
    std::vector<png_bytep> rows;
    const int status = decode_png(f, max_pixels, errors, read, pixels, rows);
    const png_uint_32 w = read.width, h = read.height;
    const int depth = read.depth, ch = read.channels;
    if (read.header_read) {
        file.format = "png";
        file.width = int(std::min<png_uint_32>(w, INT32_MAX));
        file.height = int(std::min<png_uint_32>(h, INT32_MAX));
        file.bits = depth < 8 ? 8 : depth;
    }
    if (status == 0) {
        cause = std::string("libpng: ") + (errors.message[0] ? errors.message : "out of memory");
        return 0;
    }
    if (status == 2) {
        file.too_large = true;
        cause = "the image is " + std::to_string(w) + "x" + std::to_string(h) + ", more than the limit of " +
                std::to_string(max_pixels) + " pixels";
        return 0;
    }
    file.channels = ch;
    image = Image::uninitialized(int(w), int(h), ch);
    // Per channel, a table from code to value: 8 bits by one lookup (the class's PNGs), 16 bits
    // through srgb_decode. Channel by channel, not by i % ch: the division cost more than the decode.
    float table8[4][256];
    for (int c = 0; c < ch; ++c)
        for (int k = 0; k < 256; ++k)
            table8[c][k] = is_alpha_channel(c, ch) || linear_png ? float(k) / 255 : srgb_decode_8bit(k);
    const size_t n_pixels = size_t(w) * h;
    float* out = image.data();
    for (size_t p = 0; p < n_pixels; ++p)
        for (int c = 0; c < ch; ++c) {
            const size_t i = p * size_t(ch) + size_t(c);
            if (depth == 16) {
                uint16_t v;
                std::memcpy(&v, pixels.data() + 2 * i, 2);
                const float x = float(v) / 65535;
                out[i] = is_alpha_channel(c, ch) || linear_png ? x : srgb_decode(x);
            } else {
                out[i] = table8[c][pixels[i]];
            }
        }
    return 1;
}

// An EXR file's bytes held in memory, for OpenEXR to read (OpenEXR's IStream: read throws at
// the end of the bytes, as its file stream does at the end of a file).
class ExrBytes : public Imf::IStream {
public:
    ExrBytes(const std::string& name, const std::vector<char>& bytes) : Imf::IStream(name.c_str()), bytes_(bytes) {}
    bool isMemoryMapped() const override { return true; }
    bool read(char c[], int n) override {
        std::memcpy(c, take(n), size_t(n));
        return at_ < bytes_.size();
    }
    char* readMemoryMapped(int n) override { return const_cast<char*>(take(n)); }
    uint64_t tellg() override { return at_; }
    void seekg(uint64_t pos) override { at_ = pos; }

private:
    const char* take(int n) {
        if (n < 0 || at_ > bytes_.size() || bytes_.size() - at_ < uint64_t(n)) throw Iex::InputExc("unexpected end of file");
        const char* p = bytes_.data() + at_;
        at_ += uint64_t(n);
        return p;
    }
    const std::vector<char>& bytes_;
    uint64_t at_ = 0;
};

// An EXR of the one layout phongref writes its renders in (write_exr: one part of uncompressed
// scanlines, the channels R, G and B as 32-bit FLOAT, the data window the display window from
// (0, 0)), read by
// OpenEXR directly on the calling thread: through OpenImageIO a 256 x 256 image cost 8.6 ms of
// CPU (one reader alone), mostly OpenEXR's thread pool handing scanlines to its workers and back,
// and this 0.32 ms, for the 9000 drawings of a shader class (bench/README.md, "Grading a shader
// class"). The pixels
// are the file's floats either way (OpenImageIO converts FLOAT to FLOAT by copying, and orders
// R, G, B as here). Any other file, or one that does not read, is OpenImageIO's (false), so its
// result and messages are unchanged; `size` is the file's size when opened.
bool read_plain_exr(int fd, int64_t size, int64_t max_pixels, Image& image, ImageFileInfo& file) {
    if (size < 8 || size > int64_t(INT32_MAX)) return false;
    int magic = 0;  // the EXR magic number first: any other format is not read twice
    if (pread(fd, &magic, 4, 0) != 4 || magic != Imf::MAGIC) return false;
    std::vector<char> bytes(size_t(size) + 1);
    size_t got = 0;
    while (got < bytes.size()) {
        const ssize_t n = pread(fd, bytes.data() + got, bytes.size() - got, off_t(got));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        got += size_t(n);
    }
    if (got != size_t(size)) return false;  // it grew or shrank since it was opened: OpenImageIO's to read
    bytes.resize(got);
    try {
        ExrBytes stream("exr", bytes);
        Imf::InputFile in(stream, 0);  // 0: no thread pool
        const int version = in.version();
        if (Imf::isTiled(version) || Imf::isMultiPart(version) || Imf::isNonImage(version) || !in.isComplete()) return false;
        const Imf::Header& h = in.header();
        const Imath::Box2i dw = h.dataWindow();
        if (dw != h.displayWindow() || dw.min.x != 0 || dw.min.y != 0) return false;
        const int64_t w = int64_t(dw.max.x) + 1, ht = int64_t(dw.max.y) + 1;
        if (w <= 0 || ht <= 0 || w * ht > max_pixels) return false;
        int channels = 0;
        for (auto c = h.channels().begin(); c != h.channels().end(); ++c, ++channels) {
            const std::string name = c.name();
            if ((name != "R" && name != "G" && name != "B") || c.channel().type != Imf::FLOAT || c.channel().xSampling != 1 ||
                c.channel().ySampling != 1)
                return false;
        }
        if (channels != 3) return false;
        // Uncompressed, each scanline's block is its channels one after the other in the channel
        // list's (name) order, B, G, R, each w little-endian floats (OpenEXR file layout, "Scan
        // Line Blocks"): copied here, interleaved, which OpenEXR's general per-sample conversion
        // did at about 1 ms per 256 x 256 image. A compressed file is OpenImageIO's.
        if (h.compression() != Imf::NO_COMPRESSION || std::endian::native != std::endian::little) return false;
        Image out(int(w), int(ht), 3);
        const size_t row = size_t(w);
        for (int y = 0; y < int(ht); ++y) {
            const char* data = nullptr;
            int block = 0;
            in.rawPixelData(y, data, block);
            if (block != int(12 * row)) return false;
            float* dst = out.data() + size_t(y) * row * 3;
            for (int c = 0; c < 3; ++c) {  // B, G, R in the block; R, G, B in the image
                const char* plane = data + size_t(c) * 4 * row;
                for (size_t x = 0; x < row; ++x) std::memcpy(dst + 3 * x + size_t(2 - c), plane + 4 * x, 4);
            }
        }
        image = std::move(out);
    } catch (const std::exception&) {
        return false;
    }
    file.format = "openexr";  // as OpenImageIO names it
    file.width = image.width();
    file.height = image.height();
    file.channels = 3;
    file.bits = 32;
    file.is_float = true;
    return true;
}

}  // namespace

Expected<Image> read_image(const std::string& path, bool linear_png, ImageFileInfo* info, int64_t max_pixels) {
    // A FIFO or a device (/dev/zero) would make libpng or OpenImageIO wait or read forever, so
    // both read the one regular file checked here: libpng through this FILE, OpenImageIO through
    // its descriptor.
    auto opened = open_regular_file(path, max_image_file_bytes(max_pixels));
    if (!opened) return opened.error();
    const int64_t size = opened->size();
    std::unique_ptr<FILE, int (*)(FILE*)> f(fdopen(opened->fd(), "rb"), &std::fclose);
    if (!f) return Error{path + ": cannot open: " + std::strerror(errno)};
    opened->release();  // closed with f
    {
        Image image;
        ImageFileInfo local;
        ImageFileInfo& file = info ? *info : local;
        file = {};
        std::string cause;
        const int png = read_png(f.get(), max_pixels, linear_png, image, file, cause);
        if (png == 1) return image;
        if (png == 0) return Error{path + ": " + cause};
        if (read_plain_exr(fileno(f.get()), size, max_pixels, image, file)) return image;
        file = {};
    }
    auto reader = oiio_reader();
    if (!reader) return Error{path + ": " + reader.error().message};
    Image image;
    ImageFileInfo local;
    ImageFileInfo& file = info ? *info : local;
    file = {};
    std::string cause;
    if (!(*reader.value())(path, fileno(f.get()), max_pixels, image, file, cause)) return Error{path + ": " + cause};
    const std::string& format = file.format;

    // The caller's flag decides, not oiio:ColorSpace: POV-Ray's linear PNGs still carry sRGB tags.
    if ((format == "png" || format == "jpeg") && !linear_png) {
        const int ch = image.channels();
        for (size_t i = 0; i < image.size(); ++i)
            if (!is_alpha_channel(int(i % size_t(ch)), ch)) {
                // 8-bit codes arrive as k / 255: decoded from a table, exactly as srgb_decode would.
                float& v = image.data()[i];
                const float k = std::nearbyint(v * 255);
                v = (file.bits == 8 && v == k / 255) ? srgb_decode_8bit(int(k)) : srgb_decode(v);
            }
    }
    return image;
}

int srgb_encode_8bit(float linear) { return srgb8().code(linear); }

float srgb_decode_8bit(int code) { return srgb8().decoded[std::clamp(code, 0, 255)]; }

}  // namespace phongref

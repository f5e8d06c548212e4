// Image file I/O through OpenImageIO: PNG (sRGB-encoded integers), EXR and PFM (linear float).
// Not for: colour management beyond the sRGB transfer function, or any comparison logic.
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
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

namespace phongref {

namespace fs = std::filesystem;
namespace oiio = OIIO;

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

std::string lower_extension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
    return ext;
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

std::string oiio_message(const std::string& local, const std::string& global) {
    std::string m = !local.empty() ? local : global;
    if (m.empty()) m = "unknown OpenImageIO error";
    // One line: OIIO sometimes joins several messages with newlines.
    std::replace(m.begin(), m.end(), '\n', ' ');
    while (!m.empty() && m.back() == ' ') m.pop_back();
    return m;
}

// Quantises to an unsigned integer code, rounding to nearest: a value v in [0,1] becomes
// round(v * max_code). NaN becomes 0 (clamping cannot order it).
template <class T>
std::vector<T> quantise_png(const Image& image, double max_code) {
    std::vector<T> out(image.size());
    const int ch = image.channels();
    for (size_t i = 0; i < image.size(); ++i) {
        float v = image.data()[i];
        if (!is_alpha_channel(int(i % size_t(ch)), ch)) v = srgb_encode(v);
        double clamped = std::isnan(v) ? 0.0 : std::clamp(double(v), 0.0, 1.0);
        out[i] = T(std::lround(clamped * max_code));
    }
    return out;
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

}  // namespace

Expected<bool> write_image(const std::string& path, const Image& image, bool png16) {
    const std::string ext = lower_extension(path);
    std::string format;
    if (ext == ".png") format = "png";
    else if (ext == ".exr") format = "openexr";
    else if (ext == ".pfm") format = "pfm";  // written here: OIIO 2.4 reads PFM but cannot write it
    else return Error{path + ": unsupported image extension '" + ext + "' (expected .png, .exr or .pfm)"};

    const int w = image.width(), h = image.height(), ch = image.channels();
    if (w <= 0 || h <= 0 || ch <= 0)
        return Error{path + ": cannot write an empty image (" + std::to_string(w) + "x" + std::to_string(h) + "x" +
                     std::to_string(ch) + ")"};
    if (format == "png" && ch > 4)
        return Error{path + ": PNG holds 1 to 4 channels, image has " + std::to_string(ch)};
    if (format == "pfm" && ch != 1 && ch != 3)
        return Error{path + ": PFM holds 1 or 3 channels, image has " + std::to_string(ch)};

    // Temporary name in the same folder (so rename is atomic on one file system), keeping the
    // extension because some OIIO plugins look at it. pid + a per-process counter keeps two
    // writers (processes or threads) of the same name from sharing a temporary file.
    static std::atomic<unsigned> write_counter{0};
    const fs::path final_path(path);
    const fs::path tmp_path = final_path.parent_path() /
                              ("." + final_path.stem().string() + ".tmp-" + std::to_string(getpid()) + "-" +
                               std::to_string(write_counter++) + final_path.extension().string());
    auto fail = [&](const std::string& cause) -> Expected<bool> {
        std::error_code ec;
        fs::remove(tmp_path, ec);  // best effort; the error reported is the original cause
        return Error{path + ": " + cause};
    };

    if (format == "pfm") {
        std::string cause;
        if (!write_pfm(tmp_path, image, cause)) return fail(cause);
        std::error_code ec;
        fs::rename(tmp_path, final_path, ec);
        if (ec) return fail("cannot rename temporary file: " + ec.message());
        return true;
    }

    auto out = oiio::ImageOutput::create(format);
    if (!out) return Error{path + ": " + oiio_message("", oiio::geterror())};

    oiio::ImageSpec spec;
    std::vector<uint8_t> bytes8;
    std::vector<uint16_t> bytes16;
    std::vector<float> floats;
    const void* pixels = nullptr;
    if (format == "png") {
        spec = oiio::ImageSpec(w, h, ch, png16 ? oiio::TypeDesc::UINT16 : oiio::TypeDesc::UINT8);
        // Our alpha is unassociated; without this OIIO would divide colour by alpha on write.
        spec.attribute("oiio:UnassociatedAlpha", 1);
        spec.attribute("oiio:ColorSpace", "sRGB");
        if (png16) {
            bytes16 = quantise_png<uint16_t>(image, 65535.0);
            pixels = bytes16.data();
        } else {
            bytes8 = quantise_png<uint8_t>(image, 255.0);
            pixels = bytes8.data();
        }
    } else {
        // FLOAT, not HALF: half keeps 11 significant bits, too few for the comparisons' tolerances.
        spec = oiio::ImageSpec(w, h, ch, oiio::TypeDesc::FLOAT);
        if (format == "openexr") {
            spec.channelnames = exr_channel_names(ch);
            spec.alpha_channel = ch == 4 ? 3 : -1;
            spec.attribute("compression", "zip");  // lossless
        }
        spec.attribute("oiio:ColorSpace", "Linear");
        floats.assign(image.data(), image.data() + image.size());
        pixels = floats.data();
    }

    if (!out->open(tmp_path.string(), spec)) return fail(oiio_message(out->geterror(), oiio::geterror()));
    const bool wrote = out->write_image(spec.format, pixels);
    const std::string write_error = wrote ? std::string() : oiio_message(out->geterror(), oiio::geterror());
    const bool closed = out->close();
    if (!wrote) return fail(write_error);
    if (!closed) return fail(oiio_message(out->geterror(), oiio::geterror()));
    out.reset();

    std::error_code ec;
    fs::rename(tmp_path, final_path, ec);
    if (ec) return fail("cannot rename temporary file: " + ec.message());
    return true;
}

Expected<Image> read_image(const std::string& path, bool linear_png) {
    // Ask for unassociated alpha so PNG colour is not premultiplied on read (we never premultiply).
    oiio::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = oiio::ImageInput::open(path, &config);
    if (!in) return Error{path + ": " + oiio_message("", oiio::geterror())};
    const oiio::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.depth > 1)
        return Error{path + ": unsupported image shape"};
    Image image(spec.width, spec.height, spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, oiio::TypeDesc::FLOAT, image.data()))
        return Error{path + ": " + oiio_message(in->geterror(), oiio::geterror())};
    const std::string format = in->format_name();
    in->close();

    // The caller's flag decides, not oiio:ColorSpace: POV-Ray's linear PNGs still carry sRGB tags.
    if ((format == "png" || format == "jpeg") && !linear_png) {
        const int ch = image.channels();
        for (size_t i = 0; i < image.size(); ++i)
            if (!is_alpha_channel(int(i % size_t(ch)), ch)) image.data()[i] = srgb_decode(image.data()[i]);
    }
    return image;
}

}  // namespace phongref

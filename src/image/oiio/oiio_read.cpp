// The one place phongref calls OpenImageIO: reading an image of any format as float. Built as a
// module that image_io.cpp loads on first use, because linking OpenImageIO pulls in ~260 shared
// libraries whose loading costs ~0.45 s per process on the machines phongref runs on, and a
// render that only writes an image should not pay it. Not for: writing (image_io.cpp).
#include <OpenImageIO/imageio.h>

#include <cctype>
#include <filesystem>
#include <memory>
#include <string>

#include "image/image.h"

namespace {

std::string oiio_message(const std::string& local, const std::string& global) {
    std::string m = !local.empty() ? local : global;
    if (m.empty()) m = "unknown OpenImageIO error";
    for (char& c : m)
        if (c == '\n' || c == '\r') c = ' ';
    return m;
}

// The reader for path: chosen by its extension as ImageInput::open chooses, but opened on the
// descriptor the caller checked (/proc/self/fd/N names that very file, not whatever the path
// names by now). The reader is created from the bare format name ("exr"): given a file name,
// ImageInput::create would open it by name to check it. Without an extension OpenImageIO knows,
// or when the bytes are not of that format, it tries each of its formats on the descriptor.
std::unique_ptr<OIIO::ImageInput> open_input(const std::string& path, int fd, const OIIO::ImageSpec& config, std::string& error) {
    namespace oiio = OIIO;
    const std::string fd_path = "/proc/self/fd/" + std::to_string(fd);
    // The extension without its dot, lower case (image.h's lower_extension lives in the
    // executable, which a module cannot call).
    std::string format = std::filesystem::path(path).extension().string();
    if (!format.empty()) format.erase(0, 1);
    for (char& c : format) c = char(std::tolower(static_cast<unsigned char>(c)));
    auto in = format.empty() ? nullptr : oiio::ImageInput::create(format, false, &config);
    // A file whose bytes are another format than its name says (an EXR named .png) is read as
    // what it holds, as ImageInput::open does; when no format takes it, the extension's reader
    // says why (as ImageInput::open does too: "'x.exr' is not an OpenEXR file").
    if (!in || !in->valid_file(fd_path)) {
        (void)oiio::geterror();  // "no reader for this extension": not this file's error
        if (auto any = oiio::ImageInput::open(fd_path, &config)) return any;
        if (!in) {
            error = oiio_message("", oiio::geterror());
            return nullptr;
        }
        (void)oiio::geterror();
    }
    oiio::ImageSpec spec;
    if (!in->open(fd_path, spec, config)) {
        error = oiio_message(in->geterror(), oiio::geterror());
        return nullptr;
    }
    return in;
}

// Replaces the descriptor's name in OpenImageIO's message by the path the user gave.
std::string name_path(std::string message, int fd, const std::string& path) {
    const std::string fd_path = "/proc/self/fd/" + std::to_string(fd);
    for (size_t at = message.find(fd_path); at != std::string::npos; at = message.find(fd_path, at + path.size()))
        message.replace(at, fd_path.size(), path);
    return message;
}

}  // namespace

// Reads the open regular file fd (path: its name, for the format and the messages) into image
// (float, all channels) and describes the file in info. An image of more than max_pixels is
// refused from its header, before any pixel is decoded (a file can claim 100000 x 100000 in a
// few bytes). Returns false with a one-line cause in error.
extern "C" bool phongref_oiio_read_image_v3(const std::string& path, int fd, int64_t max_pixels, phongref::Image& image,
                                             phongref::ImageFileInfo& info, std::string& error) {
    namespace oiio = OIIO;
    // Ask for unassociated alpha so PNG colour is not premultiplied on read (we never premultiply).
    oiio::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = open_input(path, fd, config, error);
    if (!in) {
        error = name_path(error, fd, path);
        return false;
    }
    const oiio::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.depth > 1 || spec.nchannels > 64) {
        error = "unsupported image shape";
        return false;
    }
    info.width = spec.width;
    info.height = spec.height;
    info.channels = spec.nchannels;
    info.bits = int(spec.format.size()) * 8;
    info.is_float = spec.format.is_floating_point();
    info.format = in->format_name();
    if (int64_t(spec.width) * spec.height > max_pixels) {
        info.too_large = true;
        error = "the image is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                ", more than the limit of " + std::to_string(max_pixels) + " pixels";
        return false;
    }
    image = phongref::Image(spec.width, spec.height, spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, oiio::TypeDesc::FLOAT, image.data())) {
        error = name_path(oiio_message(in->geterror(), oiio::geterror()), fd, path);
        return false;
    }
    in->close();
    return true;
}

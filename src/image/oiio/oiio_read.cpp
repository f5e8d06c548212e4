// The one place phongref calls OpenImageIO: reading an image of any format as float. Built as a
// module that image_io.cpp loads on first use, because linking OpenImageIO pulls in ~260 shared
// libraries whose loading costs ~0.45 s per process on the machines phongref runs on, and a
// render that only writes an image should not pay it. Not for: writing (image_io.cpp).
#include <OpenImageIO/imageio.h>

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

}  // namespace

// Reads path into image (float, all channels) and names its format ("png", "openexr", ...).
// Returns false with a one-line cause in error.
extern "C" bool phongref_oiio_read_image(const std::string& path, phongref::Image& image, std::string& format,
                                          std::string& error) {
    namespace oiio = OIIO;
    // Ask for unassociated alpha so PNG colour is not premultiplied on read (we never premultiply).
    oiio::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = oiio::ImageInput::open(path, &config);
    if (!in) {
        error = oiio_message("", oiio::geterror());
        return false;
    }
    const oiio::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.depth > 1) {
        error = "unsupported image shape";
        return false;
    }
    image = phongref::Image(spec.width, spec.height, spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, oiio::TypeDesc::FLOAT, image.data())) {
        error = oiio_message(in->geterror(), oiio::geterror());
        return false;
    }
    format = in->format_name();
    in->close();
    return true;
}

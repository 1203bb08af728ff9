// Image output through OpenImageIO.
#include "stbvh/render/image_io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace stbvh::render {

float linear_to_srgb(float v) {
    if (!(v > 0.0f)) return 0.0f;
    if (v >= 1.0f) return 1.0f;
    return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

void write_image(const std::string& path, const float* pixels, int width, int height, int channels) {
    if (width < 1 || height < 1 || channels < 1 || channels > 4)
        throw std::runtime_error("write_image: bad image shape");
    std::string ext;
    const auto dot = path.find_last_of('.');
    if (dot != std::string::npos) ext = path.substr(dot + 1);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    const bool is_float = ext == "exr" || ext == "hdr" || ext == "tif" || ext == "tiff" || ext == "pfm";
    auto out = OIIO::ImageOutput::create(path);
    if (!out) throw std::runtime_error("write_image: cannot create '" + path + "': " + OIIO::geterror());
    const size_t n = size_t(width) * height;
    if (is_float) {
        OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::FLOAT);
        if (channels == 4) spec.alpha_channel = 3;
        if (!out->open(path, spec)) throw std::runtime_error("write_image: " + out->geterror());
        if (!out->write_image(OIIO::TypeDesc::FLOAT, pixels)) throw std::runtime_error("write_image: " + out->geterror());
    } else {
        // 8-bit: sRGB-encode colour (un-premultiplied by alpha), alpha stays linear.
        std::vector<uint8_t> bytes(n * channels);
        const int colour = channels == 4 || channels == 2 ? channels - 1 : channels;
        for (size_t i = 0; i < n; ++i) {
            const float a = channels == 4 || channels == 2 ? pixels[i * channels + channels - 1] : 1.0f;
            for (int c = 0; c < channels; ++c) {
                float v = pixels[i * channels + c];
                if (c < colour) {
                    if (a > 0.0f && a < 1.0f) v /= a;
                    v = linear_to_srgb(v);
                } else {
                    v = std::clamp(v, 0.0f, 1.0f);
                }
                bytes[i * channels + c] = uint8_t(std::lround(v * 255.0f));
            }
        }
        OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
        if (channels == 4) spec.alpha_channel = 3;
        spec.attribute("oiio:ColorSpace", "sRGB");
        if (!out->open(path, spec)) throw std::runtime_error("write_image: " + out->geterror());
        if (!out->write_image(OIIO::TypeDesc::UINT8, bytes.data())) throw std::runtime_error("write_image: " + out->geterror());
    }
    if (!out->close()) throw std::runtime_error("write_image: " + out->geterror());
}

std::vector<float> read_image(const std::string& path, int& width, int& height, int& channels) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw std::runtime_error("read_image: cannot open '" + path + "': " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    width = spec.width;
    height = spec.height;
    channels = spec.nchannels;
    std::vector<float> px(size_t(width) * height * channels);
    if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, px.data()))
        throw std::runtime_error("read_image: " + in->geterror());
    in->close();
    return px;
}

}  // namespace stbvh::render

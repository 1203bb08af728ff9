// Image textures: OpenImageIO TextureSystem lookups with the Image Texture node's options.
#include "stbvh/render/texture.h"

#include <OpenImageIO/texture.h>

#include <cmath>
#include <stdexcept>

namespace stbvh::render {

namespace {
float srgb_to_linear(float c) {
    if (!(c > 0.0f)) return 0.0f;
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}
}  // namespace

struct TextureSet::Impl {
    OIIO::TextureSystem* ts = nullptr;
    std::vector<OIIO::ustring> names;
    std::vector<OIIO::TextureSystem::TextureHandle*> handles;
    ~Impl() {
        if (ts) OIIO::TextureSystem::destroy(ts);  // the shared system stays alive for the process
    }
};

TextureSet::TextureSet() = default;
TextureSet::~TextureSet() = default;
TextureSet::TextureSet(TextureSet&&) noexcept = default;
TextureSet& TextureSet::operator=(TextureSet&&) noexcept = default;

TextureSet::TextureSet(std::vector<TextureDesc> textures, float max_memory_mb) : descs_(std::move(textures)) {
    if (descs_.empty()) return;
    impl_ = std::make_unique<Impl>();
    // The process-wide TextureSystem: per-thread state of a private one would outlive it in the
    // renderer's worker threads (and Blender's own use of OIIO shares the process).
    impl_->ts = OIIO::TextureSystem::create(true);
    impl_->ts->attribute("max_memory_MB", max_memory_mb);
    impl_->ts->attribute("autotile", 64);  // untiled files (PNG, JPEG) are cached in 64x64 tiles
    impl_->ts->attribute("automip", 1);    // MIP levels made on demand for files without them
    impl_->ts->attribute("accept_untiled", 1);
    impl_->ts->attribute("accept_unmipped", 1);
    for (size_t i = 0; i < descs_.size(); ++i) {
        const OIIO::ustring name(descs_[i].path);
        impl_->ts->invalidate(name);  // the file may have changed since an earlier render
        int channels = 0;
        if (!impl_->ts->get_texture_info(name, 0, OIIO::ustring("channels"), OIIO::TypeDesc::INT, &channels) ||
            channels < 1) {
            const std::string err = impl_->ts->geterror();
            throw std::invalid_argument("textures[" + std::to_string(i) + "]: cannot read '" + descs_[i].path +
                                        "'" + (err.empty() ? "" : ": " + err));
        }
        impl_->names.push_back(name);
        impl_->handles.push_back(impl_->ts->get_texture_handle(name));
        channels_.push_back(channels);
    }
}

TexelValue TextureSet::lookup(int index, float u, float v, float dudx, float dvdx, float dudy, float dvdy) const {
    TexelValue out;
    if (!impl_ || index < 0 || size_t(index) >= descs_.size() || !std::isfinite(u) || !std::isfinite(v)) {
        out.color = Vec3f(0.0f);
        return out;
    }
    if (!std::isfinite(dudx) || !std::isfinite(dvdx) || !std::isfinite(dudy) || !std::isfinite(dvdy)) dudx = dvdx = dudy = dvdy = 0.0f;
    const TextureDesc& d = descs_[size_t(index)];
    OIIO::TextureOpt opt;
    switch (d.extension) {
        case TextureExtension::Repeat: opt.swrap = opt.twrap = OIIO::TextureOpt::WrapPeriodic; break;
        case TextureExtension::Extend: opt.swrap = opt.twrap = OIIO::TextureOpt::WrapClamp; break;
        case TextureExtension::Clip: opt.swrap = opt.twrap = OIIO::TextureOpt::WrapBlack; break;
        case TextureExtension::Mirror: opt.swrap = opt.twrap = OIIO::TextureOpt::WrapMirror; break;
    }
    switch (d.interpolation) {
        case TextureInterpolation::Closest: opt.interpmode = OIIO::TextureOpt::InterpClosest; break;
        case TextureInterpolation::Linear: opt.interpmode = OIIO::TextureOpt::InterpBilinear; break;
        case TextureInterpolation::Cubic: opt.interpmode = OIIO::TextureOpt::InterpBicubic; break;
        case TextureInterpolation::Smart: opt.interpmode = OIIO::TextureOpt::InterpSmartBicubic; break;
    }
    opt.fill = 1.0f;  // missing alpha = 1
    float rgba[4] = {0.0f, 0.0f, 0.0f, 1.0f};
    const int ch = channels_[size_t(index)];
    const int n = ch >= 4 ? 4 : (ch == 3 ? 3 : ch);
    // Blender's v runs up from the bottom row; OIIO's t runs down from the top row.
    if (!impl_->ts->texture(impl_->handles[size_t(index)], nullptr, opt, u, 1.0f - v, dudx, -dvdx, dudy, -dvdy, n, rgba)) {
        (void)impl_->ts->geterror();
        out.color = Vec3f(1.0f, 0.0f, 1.0f);  // Cycles' magenta for missing images
        return out;
    }
    if (ch == 1) rgba[1] = rgba[2] = rgba[0];
    else if (ch == 2) { rgba[3] = rgba[1]; rgba[1] = rgba[2] = rgba[0]; }
    if (d.extension == TextureExtension::Clip && (u < 0.0f || u > 1.0f || v < 0.0f || v > 1.0f)) rgba[3] = 0.0f;
    out.color = {rgba[0], rgba[1], rgba[2]};
    if (d.srgb) out.color = {srgb_to_linear(rgba[0]), srgb_to_linear(rgba[1]), srgb_to_linear(rgba[2])};
    out.alpha = rgba[3];
    return out;
}

}  // namespace stbvh::render

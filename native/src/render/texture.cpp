// Image textures: OpenImageIO TextureSystem lookups with the Image Texture node's options.
#include "stbvh/render/texture.h"

#include "stbvh/render/linear_texture_copy.h"
#include "stbvh/render/mip_image.h"
#include "stbvh/render/srgb_cell_mean.h"
#include "stbvh/render/texel_image.h"

#include <OpenImageIO/texture.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stbvh::render {

struct TextureSet::Impl {
    OIIO::TextureSystem* ts = nullptr;
    std::vector<OIIO::ustring> names;
    std::vector<OIIO::TextureSystem::TextureHandle*> handles;
    std::vector<OIIO::TextureSystem::TextureHandle*> linear;  // per texture: its linear copy (or null)
    std::vector<float> texels;  // per texture: the larger side of the finest level, in texels
    std::vector<std::shared_ptr<const TexelImage>> images;  // per texture: its finest level in memory (or null)
    std::vector<std::shared_ptr<const MipImage>> mips;  // per texture: its linear copy in memory (or null)
    ~Impl() {
        if (ts) OIIO::TextureSystem::destroy(ts);  // the shared system stays alive for the process
    }
};


TextureSet::TextureSet() = default;
TextureSet::~TextureSet() = default;
TextureSet::TextureSet(TextureSet&&) noexcept = default;
TextureSet& TextureSet::operator=(TextureSet&&) noexcept = default;

TextureSet::TextureSet(std::vector<TextureDesc> textures, float max_memory_mb, bool linear_mips, bool footprints)
    : descs_(std::move(textures)), footprints_(footprints) {
    if (descs_.empty()) return;
    impl_ = std::make_unique<Impl>();
    // The process-wide TextureSystem: per-thread state of a private one would outlive it in the
    // renderer's worker threads (and Blender's own use of OIIO shares the process).
    impl_->ts = OIIO::TextureSystem::create(true);
    impl_->ts->attribute("max_memory_MB", max_memory_mb);
    // untiled files (PNG, JPEG) are cached whole, as one tile, and read once: reading them in 64 x 64 tiles
    // decodes a JPEG from its start again for every tile above the last one read (about 3x the render time
    // of a 2048 x 2048 JPEG-textured model, CesiumMilkTruck)
    impl_->ts->attribute("autotile", 0);
    impl_->ts->attribute("automip", 1);    // MIP levels made on demand for files without them
    impl_->ts->attribute("accept_untiled", 1);
    impl_->ts->attribute("accept_unmipped", 1);
    const float memory = std::max(0.0f, max_memory_mb) * 1024.0f * 1024.0f;
    // The slow part, in parallel over the textures (a fresh process decodes every image; one without the linear
    // copies in the disk cache makes them): the linear copies and the finest levels in memory.
    std::vector<std::string> linear_paths(descs_.size());
    std::vector<std::shared_ptr<const TexelImage>> images(descs_.size());
    std::vector<std::shared_ptr<const MipImage>> mips(descs_.size());
    tbb::parallel_for(size_t(0), descs_.size(), [&](size_t i) {
        if (linear_mips && descs_[i].srgb) {
            const bool bilinear = descs_[i].interpolation != TextureInterpolation::Closest;
            const bool periodic =
                descs_[i].extension == TextureExtension::Repeat || descs_[i].extension == TextureExtension::Mirror;
            linear_paths[i] = linear_texture_copy(descs_[i].path, bilinear, periodic);
            if (!linear_paths[i].empty()) mips[i] = MipImage::read_shared(linear_paths[i], size_t(memory));
        }
        if (TexelImage::serves(descs_[i].interpolation))
            images[i] = TexelImage::read_shared(descs_[i].path, size_t(memory), size_t(memory));
    });
    float memory_left = memory, mip_memory_left = memory;  // the copies' levels: within the budget again
    for (size_t i = 0; i < descs_.size(); ++i) {
        if (mips[i] && float(mips[i]->bytes()) > mip_memory_left) mips[i] = nullptr;  // OIIO's tile cache reads it
        if (mips[i]) mip_memory_left -= float(mips[i]->bytes());
        impl_->mips.push_back(std::move(mips[i]));
        impl_->linear.push_back(nullptr);
        if (!linear_paths[i].empty()) impl_->linear.back() = impl_->ts->get_texture_handle(OIIO::ustring(linear_paths[i]));
        const OIIO::ustring name(descs_[i].path);
        impl_->ts->invalidate(name);  // the file may have changed since an earlier render
        // the finest level in memory too, within the memory budget (as much again as OIIO's tile cache), the
        // textures in order
        std::shared_ptr<const TexelImage> image = std::move(images[i]);
        if (image && float(image->bytes()) > std::max(0.0f, memory_left)) image = nullptr;
        if (image) memory_left -= float(image->bytes());
        int channels = 0, res[2] = {1, 1};
        if (image) {  // OIIO opens the file only if a filtered lookup needs it
            channels = image->channels(), res[0] = image->width(), res[1] = image->height();
        } else if (!impl_->ts->get_texture_info(name, 0, OIIO::ustring("channels"), OIIO::TypeDesc::INT, &channels) ||
                   channels < 1) {
            const std::string err = impl_->ts->geterror();
            throw std::invalid_argument("textures[" + std::to_string(i) + "]: cannot read '" + descs_[i].path +
                                        "'" + (err.empty() ? "" : ": " + err));
        } else {
            impl_->ts->get_texture_info(name, 0, OIIO::ustring("resolution"), OIIO::TypeDesc(OIIO::TypeDesc::INT, 2), res);
        }
        impl_->texels.push_back(float(std::max(res[0], res[1])));
        impl_->names.push_back(name);
        impl_->handles.push_back(impl_->ts->get_texture_handle(name));
        impl_->images.push_back(std::move(image));
        channels_.push_back(channels);
    }
}

TexelValue TextureSet::lookup(int index, float u, float v, float dudx, float dvdx, float dudy, float dvdy) const {
    TexelValue out;
    if (!impl_ || index < 0 || size_t(index) >= descs_.size() || !std::isfinite(u) || !std::isfinite(v)) {
        out.color = Vec3f(0.0f);
        return out;
    }
    if (!footprints_ || !std::isfinite(dudx) || !std::isfinite(dvdx) || !std::isfinite(dudy) || !std::isfinite(dvdy))
        dudx = dvdx = dudy = dvdy = 0.0f;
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
    opt.anisotropic = 8;  // at most 8 probes along the footprint's major axis (pbrt's default; OIIO's is 32)
    const int ch = channels_[size_t(index)];
    const int n = ch >= 4 ? 4 : (ch == 3 ? 3 : ch);
    // One lookup; `decode`: the values are sRGB-encoded (decoded after the filter). `filtered`: over the
    // footprint, else a point lookup: the finest level with the node's interpolation, from `memory` (the image's
    // texels, if held) or else OIIO (several times the cost per call).
    const bool no_footprint = dudx == 0.0f && dvdx == 0.0f && dudy == 0.0f && dvdy == 0.0f;
    auto fetch = [&](OIIO::TextureSystem::TextureHandle* h, const TexelImage* memory, const MipImage* mip,
                     bool decode, bool filtered, TexelValue& t) {
        float rgba[4] = {0.0f, 0.0f, 0.0f, 1.0f};
        const float k = filtered ? 1.0f : 0.0f;
        // Blender's v runs up from the bottom row; OIIO's t runs down from the top row.
        const bool point = !filtered || no_footprint;
        if (!(point && memory && memory->lookup(u, 1.0f - v, d.interpolation, d.extension, n, rgba)) &&
            !(filtered && mip && mip->lookup(u, 1.0f - v, dudx, -dvdx, dudy, -dvdy, d.extension, n, rgba)) &&
            !impl_->ts->texture(h, nullptr, opt, u, 1.0f - v, k * dudx, -k * dvdx, k * dudy, -k * dvdy, n, rgba)) {
            (void)impl_->ts->geterror();
            t.color = Vec3f(1.0f, 0.0f, 1.0f);  // Cycles' magenta for missing images
            return;
        }
        if (ch == 1) rgba[1] = rgba[2] = rgba[0];
        else if (ch == 2) { rgba[3] = rgba[1]; rgba[1] = rgba[2] = rgba[0]; }
        if (d.extension == TextureExtension::Clip && (u < 0.0f || u > 1.0f || v < 0.0f || v > 1.0f)) rgba[3] = 0.0f;
        t.color = {rgba[0], rgba[1], rgba[2]};
        if (decode) t.color = {srgb_decode_fast(rgba[0]), srgb_decode_fast(rgba[1]), srgb_decode_fast(rgba[2])};
        t.alpha = rgba[3];
    };
    // sRGB images with a linear copy: magnified (footprint <= 1/2 texel) as Cycles, interpolating
    // encoded texels of the finest level (a point lookup: OIIO's filter would cost 2-4x more) and decoding;
    // minified (>= 1 texel) from the linear MIP levels, which keep the mean of Cycles' reconstruction; in
    // between a blend over log2 of the footprint.
    OIIO::TextureSystem::TextureHandle* lin = impl_->linear[size_t(index)];
    float w_lin = 0.0f;
    if (lin) {
        const float fp = std::max({std::fabs(dudx), std::fabs(dvdx), std::fabs(dudy), std::fabs(dvdy)}) *
                         impl_->texels[size_t(index)];
        w_lin = fp > 0.0f ? std::clamp(std::log2(fp) + 1.0f, 0.0f, 1.0f) : 0.0f;
    }
    if (w_lin < 1.0f)
        fetch(impl_->handles[size_t(index)], impl_->images[size_t(index)].get(), nullptr, d.srgb, !lin, out);
    if (w_lin > 0.0f) {
        TexelValue l;
        fetch(lin, nullptr, impl_->mips[size_t(index)].get(), false, true, l);
        out.color = w_lin >= 1.0f ? l.color : lerp(out.color, l.color, w_lin);
        out.alpha = w_lin >= 1.0f ? l.alpha : lerp(out.alpha, l.alpha, w_lin);
    }
    return out;
}

}  // namespace stbvh::render

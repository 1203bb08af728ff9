// Linear copies of sRGB images, made once per process for each image content and options.
#include "stbvh/render/linear_texture_copy.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <mutex>
#include <system_error>
#include <tuple>
#include <unistd.h>
#include <vector>

#include "stbvh/render/srgb_cell_mean.h"

namespace stbvh::render {

namespace {

/// Makes the copy of `path` at `out`; false if the image cannot be read or written.
bool make_linear_copy(const std::string& path, const std::string& out, bool bilinear, bool periodic) {
    OIIO::ImageBuf src(path);
    if (!src.read(0, 0, true, OIIO::TypeDesc::FLOAT)) return false;
    OIIO::ImageSpec spec = src.spec();
    const int W = spec.width, H = spec.height, C = spec.nchannels;
    // read() with force and FLOAT gives local, contiguous float pixels: used in place, not copied
    const auto* enc = static_cast<const float*>(src.localpixels());
    if (W < 1 || H < 1 || C < 1 || !enc || spec.format != OIIO::TypeDesc::FLOAT) return false;
    std::vector<float> px = srgb_cell_means(enc, W, H, C, bilinear, periodic);
    OIIO::ImageBuf lin(spec, px.data());
    OIIO::ImageSpec config;
    config.set_format(OIIO::TypeDesc::HALF);  // 11 significant bits: finer than the 8-bit images it copies
    config.tile_width = config.tile_height = 64;
    config.attribute("maketx:filtername", "box");
    config.attribute("compression", "none");  // a temporary file: zip would only cost time
    config.attribute("maketx:hash", 0);       // nor is its SHA-1 fingerprint of use
    if (!OIIO::ImageBufAlgo::make_texture(OIIO::ImageBufAlgo::MakeTxTexture, lin, out, config)) {
        (void)OIIO::geterror();
        return false;
    }
    return true;
}

/// The copies made in this process by (size, hash of the bytes, bilinear, periodic) of the source; their
/// files are removed at exit.
class CopyCache {
   public:
    ~CopyCache() {
        for (const auto& [key, file] : files_) {
            std::error_code ec;
            std::filesystem::remove(file, ec);
        }
    }
    std::string get(const std::string& path, bool bilinear, bool periodic) {
        std::ifstream in(path, std::ios::binary);
        if (!in) return "";
        const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const Key key{bytes.size(), std::hash<std::string>{}(bytes), bilinear, periodic};
        std::lock_guard<std::mutex> lock(mutex_);
        if (auto it = files_.find(key); it != files_.end() && std::filesystem::exists(it->second)) return it->second;
        const std::string out = (std::filesystem::temp_directory_path() /
                                 ("stbvh_linear_" + std::to_string(::getpid()) + "_" + std::to_string(made_) + ".exr"))
                                    .string();
        if (!make_linear_copy(path, out, bilinear, periodic)) return "";
        ++made_;
        files_[key] = out;
        return out;
    }
    int made() {
        std::lock_guard<std::mutex> lock(mutex_);
        return made_;
    }

   private:
    using Key = std::tuple<size_t, size_t, bool, bool>;
    std::mutex mutex_;
    std::map<Key, std::string> files_;
    int made_ = 0;
};

CopyCache& cache() {
    static CopyCache c;
    return c;
}

}  // namespace

std::string linear_texture_copy(const std::string& path, bool bilinear, bool periodic) {
    return cache().get(path, bilinear, periodic);
}

int linear_texture_copies_made() { return cache().made(); }

}  // namespace stbvh::render

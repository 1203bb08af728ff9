// Linear copies of sRGB images: found in this process, else in the on-disk cache, else made (and stored there).
#include "stbvh/render/linear_texture_copy.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <system_error>
#include <unistd.h>
#include <vector>

#include "stbvh/render/content_hash.h"
#include "stbvh/render/srgb_cell_mean.h"
#include "stbvh/render/texture_disk_cache.h"

namespace stbvh::render {

namespace {

/// Bumped whenever the copy's texels or file layout change: older entries of the disk cache are then not found.
constexpr int kFormatVersion = 2;  // 2: keys and entry checks hashed with XXH3-128

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Makes the copy of `path` at `out`; false if the image cannot be read or written.
bool make_linear_copy(const std::string& path, const std::string& out, bool bilinear, bool periodic,
                      LinearCopyTimes& times) {
    auto t0 = std::chrono::steady_clock::now();
    OIIO::ImageBuf src(path);
    if (!src.read(0, 0, true, OIIO::TypeDesc::FLOAT)) return false;
    OIIO::ImageSpec spec = src.spec();
    const int W = spec.width, H = spec.height, C = spec.nchannels;
    // read() with force and FLOAT gives local, contiguous float pixels: used in place, not copied
    const auto* enc = static_cast<const float*>(src.localpixels());
    if (W < 1 || H < 1 || C < 1 || !enc || spec.format != OIIO::TypeDesc::FLOAT) return false;
    times.decode += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    std::vector<float> px = srgb_cell_means(enc, W, H, C, bilinear, periodic);
    times.cell_means += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    spec.extra_attribs.clear();  // the source's metadata (EXIF, ICC profile) is of no use in the copy
    OIIO::ImageBuf lin(spec, px.data());
    OIIO::ImageSpec config;
    config.set_format(OIIO::TypeDesc::HALF);  // 11 significant bits: finer than the 8-bit images it copies
    config.tile_width = config.tile_height = 64;
    config.attribute("maketx:filtername", "box");
    config.attribute("compression", "none");  // read back by the tile cache: zip would cost time at every read
    config.attribute("maketx:hash", 0);       // nor is its SHA-1 fingerprint of use
    const bool ok = OIIO::ImageBufAlgo::make_texture(OIIO::ImageBufAlgo::MakeTxTexture, lin, out, config);
    if (!ok) (void)OIIO::geterror();
    times.make_texture += seconds_since(t0);
    return ok;
}

/// The cache key of the copy: everything the copy's bytes depend on.
std::string copy_key(const Hash128& content, size_t bytes, const std::string& path, bool bilinear, bool periodic) {
    std::string header = "unreadable";
    if (auto in = OIIO::ImageInput::open(path)) {
        const OIIO::ImageSpec& s = in->spec();
        header = std::to_string(s.width) + "x" + std::to_string(s.height) + "x" + std::to_string(s.nchannels) + " " +
                 s.format.c_str();
    } else {
        (void)OIIO::geterror();
    }
    const std::string desc = "stbvh linear texture copy v" + std::to_string(kFormatVersion) + "; OIIO " +
                             std::to_string(OIIO_VERSION) + "; content " + content.hex() + " " +
                             std::to_string(bytes) + " bytes, " + header + "; sRGB; " +
                             (bilinear ? "bilinear" : "closest") + (periodic ? " periodic" : " clamped") +
                             "; cell means 4x4; half, tiles 64, box MIP, no compression";
    return content_hash(desc.data(), desc.size()).hex();
}

/// The copies known to this process by key; files made outside the disk cache (disabled or unwritable) are
/// removed at exit.
class CopyCache {
   public:
    ~CopyCache() {
        for (const std::string& file : temporary_) {
            std::error_code ec;
            std::filesystem::remove(file, ec);
        }
    }
    std::string get(const std::string& path, bool bilinear, bool periodic) {
        auto t0 = std::chrono::steady_clock::now();
        LinearCopyTimes t;  // this call's, added to the totals at the end
        Hash128 content;
        size_t bytes = 0;
        if (!file_content_hash(path, content, bytes)) return "";
        const std::string key = copy_key(content, bytes, path, bilinear, periodic);
        t.key += seconds_since(t0);
        std::shared_ptr<std::mutex> making;  // one thread makes a key's copy; others with that key wait for it
        {
            std::lock_guard<std::mutex> lock(mutex_);
            auto& m = making_[key];
            if (!m) m = std::make_shared<std::mutex>();
            making = m;
        }
        std::lock_guard<std::mutex> key_lock(*making);
        {
            std::lock_guard<std::mutex> lock(mutex_);
            times_.key += t.key;
            if (auto it = files_.find(key); it != files_.end() && std::filesystem::exists(it->second)) {
                ++times_.found_in_process;
                return it->second;
            }
        }
        const TextureCacheConfig config = texture_cache_config();
        t0 = std::chrono::steady_clock::now();
        std::string out = texture_cache_find(config, key, "exr");
        t.find += seconds_since(t0);
        bool temporary = false;
        if (!out.empty()) {
            ++t.found_on_disk;
        } else {
            out = texture_cache_store(config, key, "exr", [&](const std::string& tmp) {
                return make_linear_copy(path, tmp, bilinear, periodic, t);
            });
            if (out.empty()) {  // no usable cache folder: a file of this process
                static std::atomic<int> serial{0};
                out = (std::filesystem::temp_directory_path() /
                       ("stbvh_linear_" + std::to_string(::getpid()) + "_" + std::to_string(serial++) + ".exr"))
                          .string();
                if (!make_linear_copy(path, out, bilinear, periodic, t)) out.clear();
                temporary = !out.empty();
            }
            t.made += !out.empty();
        }
        std::lock_guard<std::mutex> lock(mutex_);
        times_.find += t.find, times_.decode += t.decode, times_.cell_means += t.cell_means;
        times_.make_texture += t.make_texture, times_.made += t.made, times_.found_on_disk += t.found_on_disk;
        if (temporary) temporary_.push_back(out);
        if (!out.empty()) files_[key] = out;
        return out;
    }
    LinearCopyTimes times() {
        std::lock_guard<std::mutex> lock(mutex_);
        return times_;
    }

   private:
    std::mutex mutex_;
    std::map<std::string, std::string> files_;
    std::map<std::string, std::shared_ptr<std::mutex>> making_;
    std::vector<std::string> temporary_;
    LinearCopyTimes times_;
};

CopyCache& cache() {
    static CopyCache c;
    return c;
}

}  // namespace

std::string linear_texture_copy(const std::string& path, bool bilinear, bool periodic) {
    return cache().get(path, bilinear, periodic);
}

int linear_texture_copies_made() { return cache().times().made; }

LinearCopyTimes linear_texture_copy_times() { return cache().times(); }

}  // namespace stbvh::render

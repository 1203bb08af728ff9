// The on-disk cache of prepared texture data: checked entries, written by rename, evicted least recently used.
#include "stbvh/render/texture_disk_cache.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <thread>
#include <vector>

#include "stbvh/render/content_hash.h"

namespace stbvh::render {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTempPrefix = ".tmp-";

/// The sum in an entry's file name `<key>-<sum>.<ext>` if it is one of `key` (or any key if `key` is empty).
bool parse_entry(const std::string& name, const std::string& key, const std::string& ext, std::string& sum) {
    const size_t dash = name.find('-');
    const size_t dot = name.rfind('.');
    if (dash != 32 || dot == std::string::npos || dot != dash + 33) return false;
    if (!key.empty() && name.compare(0, 32, key) != 0) return false;
    if (!ext.empty() && name.compare(dot + 1, std::string::npos, ext) != 0) return false;
    sum = name.substr(dash + 1, 32);
    return true;
}

double age_seconds(const fs::file_time_type& t) {
    return std::chrono::duration<double>(fs::file_time_type::clock::now() - t).count();
}

}  // namespace

TextureCacheConfig texture_cache_config() {
    TextureCacheConfig c;
    if (const char* mb = std::getenv("STBVH_TEXTURE_CACHE_MB"); mb && *mb) {
        char* end = nullptr;
        const double v = std::strtod(mb, &end);
        if (end != mb && v >= 0.0) c.max_bytes = uint64_t(v * 1024.0 * 1024.0);
    }
    if (const char* d = std::getenv("STBVH_TEXTURE_CACHE"); d) {
        const std::string s = d;
        if (s.empty() || s == "0" || s == "off" || s == "none") return c;  // dir "": disabled
        c.dir = s;
        return c;
    }
    if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) c.dir = (fs::path(x) / "stbvh" / "textures").string();
    else if (const char* h = std::getenv("HOME"); h && *h)
        c.dir = (fs::path(h) / ".cache" / "stbvh" / "textures").string();
    return c;
}

std::string texture_cache_find(const TextureCacheConfig& config, const std::string& key, const std::string& ext) {
    if (config.dir.empty() || key.size() != 32) return "";
    std::error_code ec;
    std::vector<fs::path> candidates;
    for (fs::directory_iterator it(config.dir, ec), end; !ec && it != end; it.increment(ec)) {
        std::string sum;
        if (parse_entry(it->path().filename().string(), key, ext, sum)) candidates.push_back(it->path());
    }
    for (const fs::path& p : candidates) {
        std::string sum;
        parse_entry(p.filename().string(), key, ext, sum);
        Hash128 h;
        size_t size = 0;
        if (!file_content_hash(p.string(), h, size)) continue;  // gone meanwhile (another process evicted it)
        if (h.hex() != sum) {  // truncated or damaged: made again by the caller
            fs::remove(p, ec);
            continue;
        }
        fs::last_write_time(p, fs::file_time_type::clock::now(), ec);  // used now (LRU); a read-only folder is fine
        return p.string();
    }
    return "";
}

std::string texture_cache_store(const TextureCacheConfig& config, const std::string& key, const std::string& ext,
                                const std::function<bool(const std::string&)>& make) {
    if (config.dir.empty() || key.size() != 32) return "";
    std::error_code ec;
    fs::create_directories(config.dir, ec);
    if (ec) return "";
    static std::atomic<uint64_t> counter{0};
    const size_t tid = std::hash<std::thread::id>{}(std::this_thread::get_id());
    const fs::path tmp = fs::path(config.dir) / (std::string(kTempPrefix) + std::to_string(::getpid()) + "-" +
                                                 std::to_string(tid % 1000000) + "-" + std::to_string(counter++) +
                                                 "-" + key + "." + ext);
    bool ok = false;
    try {
        ok = make(tmp.string());
    } catch (...) {
        ok = false;
    }
    Hash128 h;
    size_t size = 0;
    if (!ok || !file_content_hash(tmp.string(), h, size) || size == 0) {
        fs::remove(tmp, ec);
        return "";
    }
    // another process may have stored the entry meanwhile (its bytes differ from ours in make_texture's time
    // stamp only): keep that one, so that the folder holds one entry per key
    if (std::string other = texture_cache_find(config, key, ext); !other.empty()) {
        fs::remove(tmp, ec);
        return other;
    }
    const fs::path out = fs::path(config.dir) / (key + "-" + h.hex() + "." + ext);
    fs::rename(tmp, out, ec);  // atomic: a reader sees the whole file or none
    if (ec) {
        fs::remove(tmp, ec);
        return "";
    }
    texture_cache_evict(config, out.string());
    return out.string();
}

int texture_cache_evict(const TextureCacheConfig& config, const std::string& keep) {
    if (config.dir.empty()) return 0;
    struct Entry {
        fs::path path;
        fs::file_time_type time;
        uint64_t size;
    };
    std::vector<Entry> entries;
    uint64_t total = 0;
    std::error_code ec;
    for (fs::directory_iterator it(config.dir, ec), end; !ec && it != end; it.increment(ec)) {
        std::error_code e2;
        const std::string name = it->path().filename().string();
        const fs::file_time_type t = it->last_write_time(e2);
        if (e2) continue;
        if (name.rfind(kTempPrefix, 0) == 0) {  // a temporary file: of a process that died, if old
            if (age_seconds(t) > 3600.0) fs::remove(it->path(), e2);
            continue;
        }
        std::string sum;
        if (!parse_entry(name, "", "", sum)) continue;  // not ours
        const uintmax_t size = it->file_size(e2);
        if (e2) continue;
        entries.push_back({it->path(), t, uint64_t(size)});
        total += size;
    }
    std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.time < b.time; });
    int removed = 0;
    for (const Entry& e : entries) {
        if (total <= config.max_bytes) break;
        if (e.path.string() == keep || age_seconds(e.time) < kEvictionGraceSeconds) continue;
        std::error_code e2;
        if (fs::remove(e.path, e2)) ++removed;
        total -= e.size;
    }
    return removed;
}

}  // namespace stbvh::render

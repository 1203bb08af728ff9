// The on-disk texture cache: entries found by key with their bytes checked, damaged ones removed, a failed
// write leaving nothing behind, least recently used entries evicted beyond the cap, the configuration from the
// environment.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "stbvh/render/content_hash.h"
#include "stbvh/render/texture_disk_cache.h"

using namespace stbvh::render;
namespace fs = std::filesystem;

namespace {

std::string fresh_dir(const std::string& name) {
    const std::string d = ::testing::TempDir() + name + "_" + std::to_string(::getpid());
    fs::remove_all(d);
    return d;
}

std::string key_of(const std::string& s) { return content_hash(s.data(), s.size()).hex(); }

auto writer(const std::string& bytes) {
    return [bytes](const std::string& path) {
        std::ofstream(path, std::ios::binary) << bytes;
        return true;
    };
}

std::string read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

size_t entries(const std::string& dir) {
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string()[0] != '.';
    return n;
}

}  // namespace

TEST(TextureDiskCache, HashSeesEveryByteAndLength) {
    std::string a(1000, 'x');
    const Hash128 h = content_hash(a.data(), a.size());
    for (size_t i : {size_t(0), size_t(31), size_t(32), size_t(500), size_t(999)}) {
        std::string b = a;
        b[i] ^= 1;
        EXPECT_FALSE(content_hash(b.data(), b.size()) == h) << i;
    }
    EXPECT_FALSE(content_hash(a.data(), a.size() - 1) == h);
    EXPECT_EQ(h.hex().size(), 32u);
    const std::string dir = fresh_dir("hash");
    fs::create_directories(dir);
    std::string big(3u << 20, 'y');  // several read chunks
    big[2u << 20] = 'z';
    std::ofstream(dir + "/f", std::ios::binary) << big;
    Hash128 hf;
    size_t size = 0;
    ASSERT_TRUE(file_content_hash(dir + "/f", hf, size));
    EXPECT_EQ(size, big.size());
    EXPECT_TRUE(hf == content_hash(big.data(), big.size()));
    EXPECT_FALSE(file_content_hash(dir + "/none", hf, size));
    fs::remove_all(dir);
}

TEST(TextureDiskCache, StoreFindAndDamagedEntries) {
    TextureCacheConfig c;
    c.dir = fresh_dir("cache_store");
    const std::string k = key_of("one");
    EXPECT_EQ(texture_cache_find(c, k, "bin"), "");  // no folder yet
    const std::string p = texture_cache_store(c, k, "bin", writer("hello texels"));
    ASSERT_FALSE(p.empty());
    EXPECT_EQ(read_all(p), "hello texels");
    EXPECT_EQ(texture_cache_find(c, k, "bin"), p);
    EXPECT_EQ(texture_cache_find(c, k, "exr"), "");  // another kind
    EXPECT_EQ(texture_cache_find(c, key_of("two"), "bin"), "");
    // storing it again (another process that missed it) keeps the one entry
    EXPECT_EQ(texture_cache_store(c, k, "bin", writer("hello texels")), p);
    EXPECT_EQ(entries(c.dir), 1u);
    std::ofstream(p, std::ios::binary) << "hello texelz";  // damaged: removed, not found
    EXPECT_EQ(texture_cache_find(c, k, "bin"), "");
    EXPECT_FALSE(fs::exists(p));
    // a failed or throwing writer leaves nothing
    EXPECT_EQ(texture_cache_store(c, k, "bin", [](const std::string&) { return false; }), "");
    EXPECT_EQ(texture_cache_store(c, k, "bin", [](const std::string& path) -> bool {
                  std::ofstream(path) << "partial";
                  throw std::runtime_error("disk full");
              }), "");
    EXPECT_EQ(entries(c.dir), 0u);
    for (const auto& e : fs::directory_iterator(c.dir)) ADD_FAILURE() << e.path();
    // disabled, or a folder that cannot be made: no entry, no throw
    TextureCacheConfig off;
    EXPECT_EQ(texture_cache_store(off, k, "bin", writer("x")), "");
    TextureCacheConfig bad;
    bad.dir = "/proc/stbvh_no_such_folder";
    EXPECT_EQ(texture_cache_store(bad, k, "bin", writer("x")), "");
    EXPECT_EQ(texture_cache_find(bad, k, "bin"), "");
    fs::remove_all(c.dir);
}

TEST(TextureDiskCache, CapEvictsLeastRecentlyUsed) {
    TextureCacheConfig c;
    c.dir = fresh_dir("cache_evict");
    c.max_bytes = 1u << 30;
    const std::string block(1000, 'b');
    std::string p[4];
    for (int i = 0; i < 4; ++i) p[i] = texture_cache_store(c, key_of("e" + std::to_string(i)), "bin", writer(block + char('0' + i)));
    const auto now = fs::file_time_type::clock::now();
    for (int i = 0; i < 4; ++i) fs::last_write_time(p[i], now - std::chrono::hours(4 - i));  // p[0] oldest
    // using p[0] makes it the most recent
    EXPECT_EQ(texture_cache_find(c, key_of("e0"), "bin"), p[0]);
    c.max_bytes = 3100;  // room for three
    EXPECT_EQ(texture_cache_evict(c), 1);  // p[1] goes, the least recently used (p[0] was used now)
    EXPECT_FALSE(fs::exists(p[1]));
    EXPECT_TRUE(fs::exists(p[0]) && fs::exists(p[2]) && fs::exists(p[3]));
    c.max_bytes = 2500;  // room for two, but p[0] was used within the grace period: p[2] and p[3] are older
    fs::last_write_time(p[3], now - std::chrono::seconds(10));
    EXPECT_EQ(texture_cache_evict(c), 1);  // p[2] goes; p[3] and p[0] are within the grace period
    EXPECT_FALSE(fs::exists(p[2]));
    EXPECT_TRUE(fs::exists(p[0]) && fs::exists(p[3]));
    fs::last_write_time(p[0], now - std::chrono::hours(1));
    EXPECT_EQ(texture_cache_evict(c), 0);  // within the cap now
    // an old temporary file of a process that died goes too; files not the cache's stay
    const std::string tmp = c.dir + "/.tmp-1-2-3-x.bin", other = c.dir + "/notes.txt";
    std::ofstream(tmp) << "x";
    std::ofstream(other) << "y";
    fs::last_write_time(tmp, now - std::chrono::hours(2));
    texture_cache_evict(c);
    EXPECT_FALSE(fs::exists(tmp));
    EXPECT_TRUE(fs::exists(other));
    fs::remove_all(c.dir);
}

TEST(TextureDiskCache, ConfigFromTheEnvironment) {
    ::setenv("STBVH_TEXTURE_CACHE", "/some/folder", 1);
    ::setenv("STBVH_TEXTURE_CACHE_MB", "3", 1);
    TextureCacheConfig c = texture_cache_config();
    EXPECT_EQ(c.dir, "/some/folder");
    EXPECT_EQ(c.max_bytes, 3u << 20);
    for (const char* off : {"off", "0", "none", ""}) {
        ::setenv("STBVH_TEXTURE_CACHE", off, 1);
        EXPECT_EQ(texture_cache_config().dir, "") << off;
    }
    ::unsetenv("STBVH_TEXTURE_CACHE");
    ::unsetenv("STBVH_TEXTURE_CACHE_MB");
    ::setenv("XDG_CACHE_HOME", "/xdg", 1);
    EXPECT_EQ(texture_cache_config().dir, "/xdg/stbvh/textures");
    EXPECT_EQ(texture_cache_config().max_bytes, 2048ull << 20);
    ::unsetenv("XDG_CACHE_HOME");
    if (const char* home = std::getenv("HOME"))
        EXPECT_EQ(texture_cache_config().dir, std::string(home) + "/.cache/stbvh/textures");
}

// A fast 128-bit hash of bytes: xxHash's XXH3-128 (Debian libxxhash-dev, header-only: XXH_INLINE_ALL compiles
// it into this file, so the module and the extension carry no libxxhash dependency).
#include "stbvh/render/content_hash.h"

#include <cstdio>
#include <vector>

#define XXH_INLINE_ALL
#include <xxhash.h>

namespace stbvh::render {

namespace {

Hash128 from_xxh(XXH128_hash_t h) {
    Hash128 out;
    out.lo = h.low64;
    out.hi = h.high64;
    return out;
}

}  // namespace

std::string Hash128::hex() const {
    char buf[33];
    std::snprintf(buf, sizeof(buf), "%016llx%016llx", (unsigned long long)hi, (unsigned long long)lo);
    return buf;
}

Hash128 content_hash(const void* data, size_t n) { return from_xxh(XXH3_128bits(data, n)); }

bool file_content_hash(const std::string& path, Hash128& out, size_t& size) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return false;
    XXH3_state_t state;
    XXH3_INITSTATE(&state);
    XXH3_128bits_reset(&state);
    constexpr size_t kChunk = size_t(1) << 20;
    std::vector<unsigned char> buf(kChunk);
    size = 0;
    while (true) {
        const size_t got = std::fread(buf.data(), 1, kChunk, f);
        size += got;
        XXH3_128bits_update(&state, buf.data(), got);
        if (got < kChunk) break;
    }
    const bool ok = !std::ferror(f);
    std::fclose(f);
    if (!ok) return false;
    out = from_xxh(XXH3_128bits_digest(&state));
    return true;
}

}  // namespace stbvh::render

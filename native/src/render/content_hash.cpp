// A fast 128-bit hash of bytes (four lanes of 64-bit multiply-rotate, finalized with a murmur3 mix).
#include "stbvh/render/content_hash.h"

#include <cstdio>
#include <cstring>
#include <vector>

namespace stbvh::render {

namespace {

constexpr uint64_t kP1 = 0x9E3779B185EBCA87ull, kP2 = 0xC2B2AE3D27D4EB4Full, kP3 = 0x165667B19E3779F9ull;

inline uint64_t rotl(uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
inline uint64_t load64(const unsigned char* p) {
    uint64_t v;
    std::memcpy(&v, p, 8);
    return v;
}
inline uint64_t round(uint64_t acc, uint64_t v) { return rotl(acc + v * kP2, 31) * kP1; }
inline uint64_t fmix(uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ull;
    k ^= k >> 33;
    return k;
}

}  // namespace

std::string Hash128::hex() const {
    char buf[33];
    std::snprintf(buf, sizeof(buf), "%016llx%016llx", (unsigned long long)hi, (unsigned long long)lo);
    return buf;
}

namespace {

/// The hash state over a stream of bytes fed in chunks whose sizes are multiples of 32 (the last one any size).
class Hasher {
   public:
    void blocks(const unsigned char* p, size_t n) {  // n a multiple of 32
        for (size_t i = 0; i < n; i += 32) {
            a_ = round(a_, load64(p + i));
            b_ = round(b_, load64(p + i + 8));
            c_ = round(c_, load64(p + i + 16));
            d_ = round(d_, load64(p + i + 24));
        }
        len_ += n;
    }
    Hash128 finish(const unsigned char* p, size_t n) {  // the last chunk, any size
        const size_t full = n / 32 * 32;
        blocks(p, full);
        p += full, n -= full;
        uint64_t tail = 0;
        size_t i = 0;
        for (; i + 8 <= n; i += 8) tail = round(tail ^ kP3, load64(p + i));
        uint64_t last = 0;
        for (size_t k = 0; i < n; ++i, ++k) last |= uint64_t(p[i]) << (8 * k);
        tail = round(tail ^ kP3, last);
        const uint64_t len = len_ + n;
        Hash128 h;
        h.lo = fmix(rotl(a_, 1) + rotl(b_, 7) + rotl(c_, 12) + rotl(d_, 18) + tail * kP3 + len);
        h.hi = fmix((a_ ^ rotl(b_, 13)) * kP1 + (c_ ^ rotl(d_, 29)) * kP2 + rotl(tail, 17) + len * kP3);
        return h;
    }

   private:
    uint64_t a_ = kP1 + kP2, b_ = kP2, c_ = 0, d_ = 0 - kP1, len_ = 0;
};

}  // namespace

Hash128 content_hash(const void* data, size_t n) {
    return Hasher().finish(static_cast<const unsigned char*>(data), n);
}

bool file_content_hash(const std::string& path, Hash128& out, size_t& size) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return false;
    constexpr size_t kChunk = size_t(1) << 20;  // a multiple of 32
    std::vector<unsigned char> buf(kChunk);
    Hasher h;
    size = 0;
    size_t got = 0;
    bool ok = true;
    while (true) {
        got = std::fread(buf.data(), 1, kChunk, f);
        size += got;
        if (got < kChunk) break;
        h.blocks(buf.data(), got);
    }
    ok = !std::ferror(f);
    std::fclose(f);
    if (!ok) return false;
    out = h.finish(buf.data(), got);
    return true;
}

}  // namespace stbvh::render

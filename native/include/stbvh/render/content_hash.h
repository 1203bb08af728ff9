#pragma once
/// \file A fast 128-bit hash of bytes, for keying prepared texture data by image content and for checking that
/// a cache entry read back is the one written. Not cryptographic: it guards against accidents (truncated or
/// damaged files, different images), not against an adversary.

#include <cstddef>
#include <cstdint>
#include <string>

namespace stbvh::render {

/// 128 bits of hash of `n` bytes at `data`.
struct Hash128 {
    uint64_t lo = 0, hi = 0;
    bool operator==(const Hash128&) const = default;
    /// 32 lowercase hex digits.
    std::string hex() const;
};

/// The hash of `n` bytes at `data` (xxHash XXH3-128, tens of GB/s).
Hash128 content_hash(const void* data, size_t n);

/// The hash of the bytes of the file at `path`; false if it cannot be read. `size` receives its size.
bool file_content_hash(const std::string& path, Hash128& out, size_t& size);

}  // namespace stbvh::render

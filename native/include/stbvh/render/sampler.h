#pragma once
/// \file Low-discrepancy sampler: Sobol' (0,2)-sequence with hash-based Owen scrambling
/// (Burley, "Practical Hash-based Owen Scrambling", JCGT 2020). Dimensions come in pairs; each
/// pair gets its own shuffled index and scrambling seed (padding), so every 2-D projection is a
/// stratified (0,2)-sequence and the whole sampler is deterministic for a pixel, sample and seed.

#include <cstdint>

namespace stbvh::render {

/// Mix 32 bits (a murmur-style finalizer with good avalanche; "lowbias32" by C. Wellons).
inline uint32_t hash_u32(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

/// Combine a hash with another value (boost-style, then re-mixed).
inline uint32_t hash_combine(uint32_t seed, uint32_t v) {
    return hash_u32(seed ^ (v + 0x9e3779b9u + (seed << 6) + (seed >> 2)));
}

/// Reverse the 32 bits of x: swap bit pairs, nibble halves, nibbles, then the bytes (no table loads).
inline uint32_t reverse_bits(uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
    return __builtin_bswap32(x);
}

/// Laine–Karras style permutation: an Owen scramble of the bit-reversed value (Burley 2020, listing 2).
inline uint32_t laine_karras_permutation(uint32_t x, uint32_t seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}

/// Nested uniform (Owen) scramble of a 32-bit fixed-point value.
inline uint32_t nested_uniform_scramble(uint32_t x, uint32_t seed) {
    return reverse_bits(laine_karras_permutation(reverse_bits(x), seed));
}

/// First Sobol' dimension (van der Corput radical inverse in base 2), 32-bit fixed point.
inline uint32_t sobol_dim0(uint32_t i) { return reverse_bits(i); }

/// Second Sobol' dimension, 32-bit fixed point, bit by bit: the XOR of the direction numbers
/// v_k (v_0 = 2^31, v_{k+1} = v_k ^ (v_k >> 1)) of the set bits k of i.
constexpr uint32_t sobol_dim1_bitwise(uint32_t i) {
    uint32_t r = 0;
    for (uint32_t v = 1u << 31; i; i >>= 1, v ^= v >> 1)
        if (i & 1u) r ^= v;
    return r;
}

/// sobol_dim1_bitwise of each byte value at each of the 4 byte positions of an index.
struct SobolDim1Tables {
    uint32_t t[4][256];
    constexpr SobolDim1Tables() : t{} {
        for (int b = 0; b < 4; ++b)
            for (uint32_t x = 0; x < 256; ++x) t[b][x] = sobol_dim1_bitwise(x << (8 * b));
    }
};
inline constexpr SobolDim1Tables kSobolDim1Tables{};

/// Second Sobol' dimension, 32-bit fixed point: linear over GF(2) in the bits of i, so the XOR of one
/// table entry per byte (the scrambled indices use all 32 bits: 32 data-dependent steps bit by bit).
inline uint32_t sobol_dim1(uint32_t i) {
    const auto& t = kSobolDim1Tables.t;
    return t[0][i & 255u] ^ t[1][(i >> 8) & 255u] ^ t[2][(i >> 16) & 255u] ^ t[3][i >> 24];
}

/// 32-bit fixed point to a float in [0, 1).
inline float u32_to_unit_float(uint32_t x) { return float(x >> 8) * (1.0f / 16777216.0f); }

/// A 2-D sample point.
struct Sample2 {
    float x, y;  ///< both in [0, 1)
};

/// The samples of one pixel: dimension pair `d` of sample `index` is a shuffled, Owen-scrambled
/// point of the 2-D Sobol' sequence. Consecutive sample indices of one pixel fill the square
/// progressively (any power-of-two prefix is stratified).
class PixelSampler {
   public:
    /// Sampler for the pixel with a given hash (from pixel coordinates and the render seed).
    explicit PixelSampler(uint32_t pixel_hash) : pixel_hash_(pixel_hash) {}

    /// Hash of a pixel and the render seed.
    static uint32_t pixel_hash(uint32_t x, uint32_t y, uint32_t seed) {
        return hash_combine(hash_combine(hash_u32(seed + 0x632be5abu), x), y);
    }

    /// Dimension pair `dim` of sample `index`, both in [0, 1).
    Sample2 get2(uint32_t index, uint32_t dim) const {
        const uint32_t s = hash_combine(pixel_hash_, dim);
        const uint32_t i = nested_uniform_scramble(index, s);
        // nested_uniform_scramble(sobol_dim0(i), .): the scramble's first bit reversal undoes sobol_dim0's
        const uint32_t x = reverse_bits(laine_karras_permutation(i, hash_combine(s, 0xa511e9b3u)));
        const uint32_t y = nested_uniform_scramble(sobol_dim1(i), hash_combine(s, 0x63d83595u));
        return {u32_to_unit_float(x), u32_to_unit_float(y)};
    }

   private:
    uint32_t pixel_hash_;
};

/// Which dimension pair each decision of a path uses.
namespace dims {
inline constexpr uint32_t kFilter = 0;      ///< pixel filter offset (x, y)
inline constexpr uint32_t kTime = 1;        ///< shutter time (x), spare (y)
inline constexpr uint32_t kLens = 2;        ///< point on the aperture (depth of field)
inline constexpr uint32_t kBounceBase = 3;  ///< first pair of bounce 0
inline constexpr uint32_t kPerBounce = 3;   ///< pairs per bounce: RR, light pick + point, BSDF
/// Light threshold roulette of bounce v: pair kLightTerminate + v (x), apart from the others so that
/// turning the threshold on leaves every other decision's samples as they were.
inline constexpr uint32_t kLightTerminate = 1u << 20;
}  // namespace dims

}  // namespace stbvh::render

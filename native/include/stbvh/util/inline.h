#pragma once
/// \file STBVH_INLINE: force inlining of the small functions on the traversal and leaf hot paths.

#if defined(__GNUC__) || defined(__clang__)
#define STBVH_INLINE inline __attribute__((always_inline))
#else
#define STBVH_INLINE inline
#endif

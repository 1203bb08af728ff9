#pragma once
/// \file Linear copies of sRGB images for minified lookups: tiled, MIP-mapped half-float EXR files whose texels
/// are srgb_cell_means of the image, so that MIP levels average linear values and keep Cycles' mean. A copy is
/// made once for each image content and options and kept in the on-disk cache (texture_disk_cache.h), where
/// later renders and later processes (a render farm's process per frame) find it instead of remaking it; with
/// the cache disabled or unwritable, once per process in the temporary folder, removed when the process exits.

#include <string>

namespace stbvh::render {

/// The path of the linear copy of the sRGB image at `path` (`bilinear`: of Cycles' full-resolution
/// reconstruction, neighbours wrapped if `periodic`; else of its decoded texels), found among the copies of
/// images with the same bytes (in this process, then in the disk cache) or made now; "" if the image cannot be
/// read or converted. Thread-safe.
std::string linear_texture_copy(const std::string& path, bool bilinear, bool periodic);

/// How many copies linear_texture_copy has made in this process (not found): for tests.
int linear_texture_copies_made();

/// Where linear_texture_copy's time went in this process (seconds, totals), and how copies were obtained.
struct LinearCopyTimes {
    double key = 0.0;           ///< hashing the image's bytes and reading its header
    double find = 0.0;          ///< looking up and checking disk cache entries
    double decode = 0.0;        ///< decoding images to float (copies made)
    double cell_means = 0.0;    ///< srgb_cell_means
    double make_texture = 0.0;  ///< MIP levels and the EXR file
    int made = 0, found_on_disk = 0, found_in_process = 0;
};
/// The totals of this process so far.
LinearCopyTimes linear_texture_copy_times();

}  // namespace stbvh::render

#pragma once
/// \file An on-disk cache of prepared texture data (the linear MIP copies of linear_texture_copy.h), shared by
/// processes: a render farm's fresh process per frame finds what an earlier process made instead of remaking it.
///
/// Entries are files `<key>-<sum>.<ext>` in one folder, `key` the 32 hex digits of the hash of everything the
/// entry depends on (image content, options, format version), `sum` the hash of the entry's own bytes. An entry
/// is written to a temporary file in the same folder and renamed into place, so two processes writing the same
/// entry at once each rename a whole file; a reader checks the bytes against `sum` and removes an entry that
/// does not match (truncated or damaged), which is then made again. Each use sets the entry's modification time;
/// when the folder's entries exceed the size cap, the least recently used are removed (never one used in the last
/// kEvictionGraceSeconds, which a process may still be about to open).

#include <cstdint>
#include <functional>
#include <string>

namespace stbvh::render {

/// Where the cache lives and how large it may grow.
struct TextureCacheConfig {
    std::string dir;                       ///< the folder; "" = no cache (copies are made per process)
    uint64_t max_bytes = 2048ull << 20;    ///< size cap of the folder's entries
};

/// Entries used this recently are not evicted, whatever the cap.
constexpr double kEvictionGraceSeconds = 300.0;

/// The configuration from the environment, read at each call: `STBVH_TEXTURE_CACHE` names the folder ("off",
/// "0" or "none" disable the cache); unset, `$XDG_CACHE_HOME/stbvh/textures` or else `~/.cache/stbvh/textures`
/// (no cache without either). `STBVH_TEXTURE_CACHE_MB` is the size cap in MiB (default 2048).
TextureCacheConfig texture_cache_config();

/// The path of a valid entry `key` with extension `ext` (its bytes match its sum; its time is set to now), or ""
/// if there is none. Entries of `key` that do not match are removed. Never throws.
std::string texture_cache_find(const TextureCacheConfig& config, const std::string& key, const std::string& ext);

/// Makes entry `key`: `make(path)` writes the data to the temporary file `path` (false: failed); the file is then
/// summed and renamed into place, and the least recently used entries beyond the cap removed. Returns the entry's
/// path, or "" if the folder cannot be made or written or `make` failed (nothing is left behind). Never throws.
std::string texture_cache_store(const TextureCacheConfig& config, const std::string& key, const std::string& ext,
                                const std::function<bool(const std::string&)>& make);

/// Removes the least recently used entries while the folder's entries exceed `config.max_bytes` (never `keep`,
/// nor one used within kEvictionGraceSeconds), and temporary files left for more than an hour by processes that
/// died. Returns the number of entries removed. Never throws.
int texture_cache_evict(const TextureCacheConfig& config, const std::string& keep = "");

}  // namespace stbvh::render

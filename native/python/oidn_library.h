#pragma once
/// \file OpenImageDenoise's C API loaded at run time (dlopen) from the library PyPI's pyoidn ships
/// (pyoidn/oidn/lib/libOpenImageDenoise.so), and the filter chain of stbvh/denoise.py on it: Cycles' "RT" filter
/// (intern/cycles/integrator/denoiser_oidn.cpp), the guides first when prefiltering, then the colour with
/// `hdr` on. No OIDN header is needed: the few C signatures and enum values are declared here, as OIDN 2's
/// include/OpenImageDenoise/oidn.h has them (RenderKit/oidn; the same declarations are in pyoidn 2.5's capi.py,
/// the wheel the add-on bundles). Nothing here runs Python: the render session's thread denoises with it.

#include <atomic>
#include <memory>
#include <stdexcept>
#include <string>

namespace stbvh::python {

/// What went wrong loading or running OIDN; the message is the report shown to the user.
struct OidnError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

/// The OIDN 2.x C functions the denoiser calls, resolved from one loaded library (never unloaded: its worker
/// threads and TBB state outlive any one use).
struct OidnLibrary;

/// Load OIDN from `path` (RTLD_NOW | RTLD_LOCAL) once per path in this process and resolve its functions;
/// thread-safe. Throws OidnError naming the path and the loader's message or the missing symbol. A failed load
/// is not remembered (the file may appear later).
std::shared_ptr<const OidnLibrary> load_oidn(const std::string& path);

/// A CPU device of one loaded OIDN and its "RT" filters, used by one thread at a time (the render session's).
class OidnDenoiser {
   public:
    /// Make and commit the CPU device (`setAffinity` off, as stbvh/denoise.py and Cycles do). Throws OidnError.
    explicit OidnDenoiser(std::shared_ptr<const OidnLibrary> library);
    ~OidnDenoiser();
    OidnDenoiser(const OidnDenoiser&) = delete;
    OidnDenoiser& operator=(const OidnDenoiser&) = delete;

    /// The library's version as OIDN reports it (major * 10000 + minor * 100 + patch).
    int version() const;

    /// Denoise `color` (RGBA, `width` x `height`, rows as given) guided by `albedo` and `normal` (RGB each, both
    /// null or both set) into `out` (RGBA; alpha copied from `color`). `prefilter`: the guides are denoised
    /// first and the colour filter is told they are clean (Cycles' "Accurate"); else they go in as they are
    /// ("Fast"). `cancel` (may be null) is polled by OIDN's progress monitor: when it turns true the call
    /// returns false at OIDN's next progress step, `out` undefined. Throws OidnError on an OIDN error.
    bool denoise(const float* color, const float* albedo, const float* normal, int width, int height, bool prefilter,
                 float* out, const std::atomic<bool>* cancel);

   private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace stbvh::python

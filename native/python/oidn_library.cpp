// OpenImageDenoise through its C API, loaded with dlopen (oidn_library.h). The declarations below are OIDN 2's
// (include/OpenImageDenoise/oidn.h of RenderKit/oidn, and pyoidn 2.5.1's capi.py, which declares the same C API
// for the library it bundles): handles are opaque pointers, the enums are C ints with these values.

#include "oidn_library.h"

#include <dlfcn.h>

#include <cmath>
#include <cstddef>
#include <map>
#include <mutex>
#include <vector>

namespace stbvh::python {
namespace {

using Device = struct OIDNDeviceImpl*;
using Filter = struct OIDNFilterImpl*;
using ProgressFn = bool (*)(void* user, double n);

constexpr int kDeviceTypeCpu = 1;     ///< OIDN_DEVICE_TYPE_CPU
constexpr int kFormatFloat3 = 3;      ///< OIDN_FORMAT_FLOAT3 (OIDN_FORMAT_FLOAT = 1, then FLOAT2, FLOAT3)
constexpr int kErrorNone = 0;         ///< OIDN_ERROR_NONE
constexpr int kErrorCancelled = 6;    ///< OIDN_ERROR_CANCELLED
constexpr int kMinimumVersion = 20000;  ///< OIDN 2.0: the API declared here

}  // namespace

struct OidnLibrary {
    std::string path;
    Device (*oidnNewDevice)(int type) = nullptr;
    bool (*oidnIsCPUDeviceSupported)() = nullptr;
    void (*oidnCommitDevice)(Device) = nullptr;
    void (*oidnReleaseDevice)(Device) = nullptr;
    void (*oidnSetDeviceBool)(Device, const char*, bool) = nullptr;
    int (*oidnGetDeviceInt)(Device, const char*) = nullptr;
    int (*oidnGetDeviceError)(Device, const char** message) = nullptr;
    Filter (*oidnNewFilter)(Device, const char* type) = nullptr;
    void (*oidnSetSharedFilterImage)(Filter, const char* name, void* ptr, int format, size_t width, size_t height,
                                     size_t byte_offset, size_t pixel_byte_stride, size_t row_byte_stride) = nullptr;
    void (*oidnUnsetFilterImage)(Filter, const char* name) = nullptr;
    void (*oidnSetFilterBool)(Filter, const char* name, bool value) = nullptr;
    void (*oidnSetFilterProgressMonitorFunction)(Filter, ProgressFn, void* user) = nullptr;
    void (*oidnCommitFilter)(Filter) = nullptr;
    void (*oidnExecuteFilter)(Filter) = nullptr;
    void (*oidnReleaseFilter)(Filter) = nullptr;
};

namespace {

template <typename Fn>
void resolve(void* handle, const std::string& path, const char* name, Fn& fn) {
    dlerror();
    void* sym = dlsym(handle, name);
    if (sym == nullptr)
        throw OidnError("the OpenImageDenoise library " + path + " has no " + name +
                        " (OpenImageDenoise 2.x is needed)");
    fn = reinterpret_cast<Fn>(sym);
}

std::shared_ptr<const OidnLibrary> open_library(const std::string& path) {
    if (path.empty()) throw OidnError("no OpenImageDenoise library path was given");
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
        const char* why = dlerror();
        throw OidnError("the OpenImageDenoise library does not load: " + std::string(why ? why : path));
    }
    // Never dlclose'd, even when a symbol is missing: a library that has run its constructors may have
    // started threads.
    auto lib = std::make_shared<OidnLibrary>();
    lib->path = path;
    resolve(handle, path, "oidnNewDevice", lib->oidnNewDevice);
    resolve(handle, path, "oidnIsCPUDeviceSupported", lib->oidnIsCPUDeviceSupported);
    resolve(handle, path, "oidnCommitDevice", lib->oidnCommitDevice);
    resolve(handle, path, "oidnReleaseDevice", lib->oidnReleaseDevice);
    resolve(handle, path, "oidnSetDeviceBool", lib->oidnSetDeviceBool);
    resolve(handle, path, "oidnGetDeviceInt", lib->oidnGetDeviceInt);
    resolve(handle, path, "oidnGetDeviceError", lib->oidnGetDeviceError);
    resolve(handle, path, "oidnNewFilter", lib->oidnNewFilter);
    resolve(handle, path, "oidnSetSharedFilterImage", lib->oidnSetSharedFilterImage);
    resolve(handle, path, "oidnUnsetFilterImage", lib->oidnUnsetFilterImage);
    resolve(handle, path, "oidnSetFilterBool", lib->oidnSetFilterBool);
    resolve(handle, path, "oidnSetFilterProgressMonitorFunction", lib->oidnSetFilterProgressMonitorFunction);
    resolve(handle, path, "oidnCommitFilter", lib->oidnCommitFilter);
    resolve(handle, path, "oidnExecuteFilter", lib->oidnExecuteFilter);
    resolve(handle, path, "oidnReleaseFilter", lib->oidnReleaseFilter);
    return lib;
}

/// OIDN's progress monitor: false (cancel) once the flag at `user` is set.
bool keep_going(void* user, double /*progress*/) {
    const auto* cancel = static_cast<const std::atomic<bool>*>(user);
    return cancel == nullptr || !cancel->load();
}

/// Throw OidnError naming the first non-finite value of an image of `channels` floats a pixel (the first three
/// checked), as stbvh/denoise.py's ValueError does.
void check_finite(const float* px, int width, int height, int channels, const char* name) {
    const size_t n = size_t(width) * size_t(height);
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c)
            if (!std::isfinite(px[i * size_t(channels) + size_t(c)]))
                throw OidnError(std::string("the ") + name + " image is not finite at pixel (" +
                                std::to_string(i % size_t(width)) + ", " + std::to_string(i / size_t(width)) + ")");
}

}  // namespace

std::shared_ptr<const OidnLibrary> load_oidn(const std::string& path) {
    static std::mutex mutex;
    static std::map<std::string, std::shared_ptr<const OidnLibrary>> loaded;
    std::lock_guard<std::mutex> lock(mutex);
    auto it = loaded.find(path);
    if (it != loaded.end()) return it->second;
    std::shared_ptr<const OidnLibrary> lib = open_library(path);
    loaded.emplace(path, lib);
    return lib;
}

struct OidnDenoiser::Impl {
    std::shared_ptr<const OidnLibrary> lib;
    Device device = nullptr;
    Filter color = nullptr, albedo = nullptr, normal = nullptr;
    bool color_guided = false;  ///< the colour filter has albedo and normal images set
    std::vector<float> clean_albedo, clean_normal;  ///< the prefiltered guides

    /// The device's pending error as OidnError (cancelled: false), or true when there is none.
    bool check(const std::string& what) const {
        const char* message = nullptr;
        const int code = lib->oidnGetDeviceError(device, &message);
        if (code == kErrorNone) return true;
        if (code == kErrorCancelled) return false;
        throw OidnError("OpenImageDenoise failed (" + what +
                        "): " + (message ? message : "error " + std::to_string(code)));
    }

    Filter filter(Filter& slot) {
        if (slot == nullptr) {
            slot = lib->oidnNewFilter(device, "RT");
            if (slot == nullptr) check("new filter");
            if (slot == nullptr) throw OidnError("OpenImageDenoise could not make its RT filter");
        }
        return slot;
    }

    void image(Filter f, const char* name, const float* px, int channels, int width, int height) {
        const size_t pixel = sizeof(float) * size_t(channels);
        lib->oidnSetSharedFilterImage(f, name, const_cast<float*>(px), kFormatFloat3, size_t(width), size_t(height), 0,
                                      pixel, pixel * size_t(width));
    }

    /// Commit and execute `f`; false when cancelled.
    bool run(Filter f, const std::atomic<bool>* cancel, const std::string& what) {
        lib->oidnSetFilterProgressMonitorFunction(f, &keep_going, const_cast<std::atomic<bool>*>(cancel));
        lib->oidnCommitFilter(f);
        lib->oidnExecuteFilter(f);
        return check(what) && !(cancel != nullptr && cancel->load());
    }

    /// Denoise the guide `px` on its own ("RT" with only that image, as stbvh/denoise.py prefilters) into `out`.
    bool prefilter(Filter& slot, const char* name, const float* px, int width, int height, std::vector<float>& out,
                   const std::atomic<bool>* cancel) {
        Filter f = filter(slot);
        out.resize(size_t(width) * size_t(height) * 3);
        image(f, name, px, 3, width, height);
        image(f, "output", out.data(), 3, width, height);
        return run(f, cancel, name);
    }
};

OidnDenoiser::OidnDenoiser(std::shared_ptr<const OidnLibrary> library) : impl_(std::make_unique<Impl>()) {
    Impl& d = *impl_;
    d.lib = std::move(library);
    if (!d.lib->oidnIsCPUDeviceSupported()) throw OidnError("OpenImageDenoise does not support this CPU");
    d.device = d.lib->oidnNewDevice(kDeviceTypeCpu);
    if (d.device == nullptr) {
        const char* message = nullptr;
        d.lib->oidnGetDeviceError(nullptr, &message);
        throw OidnError(std::string("OpenImageDenoise could not create a CPU device: ") +
                        (message ? message : "no message"));
    }
    d.lib->oidnSetDeviceBool(d.device, "setAffinity", false);  // as Cycles: thread placement stays the host's
    d.lib->oidnCommitDevice(d.device);
    try {
        d.check("CPU device");
        if (version() < kMinimumVersion)
            throw OidnError("the OpenImageDenoise library " + d.lib->path + " is version " + std::to_string(version()) +
                            ", 2.0 or later is needed");
    } catch (...) {
        d.lib->oidnReleaseDevice(d.device);
        throw;
    }
}

OidnDenoiser::~OidnDenoiser() {
    Impl& d = *impl_;
    for (Filter f : {d.color, d.albedo, d.normal})
        if (f != nullptr) d.lib->oidnReleaseFilter(f);
    d.lib->oidnReleaseDevice(d.device);
}

int OidnDenoiser::version() const { return impl_->lib->oidnGetDeviceInt(impl_->device, "version"); }

bool OidnDenoiser::denoise(const float* color, const float* albedo, const float* normal, int width, int height,
                           bool prefilter, float* out, const std::atomic<bool>* cancel) {
    Impl& d = *impl_;
    if (width < 1 || height < 1) throw OidnError("the image to denoise is empty");
    if ((albedo == nullptr) != (normal == nullptr))
        throw OidnError("the albedo and normal guides go together (OpenImageDenoise takes a normal with an albedo)");
    check_finite(color, width, height, 4, "colour");
    if (albedo != nullptr) {
        check_finite(albedo, width, height, 3, "albedo");
        check_finite(normal, width, height, 3, "normal");
    }
    const bool guided = albedo != nullptr;
    if (guided && prefilter) {  // Cycles' "Accurate": the guides cleaned first, on their own
        if (!d.prefilter(d.albedo, "albedo", albedo, width, height, d.clean_albedo, cancel)) return false;
        if (!d.prefilter(d.normal, "normal", normal, width, height, d.clean_normal, cancel)) return false;
        albedo = d.clean_albedo.data();
        normal = d.clean_normal.data();
    }
    Filter f = d.filter(d.color);
    d.image(f, "color", color, 4, width, height);  // RGB of RGBA: a 16-byte pixel stride
    d.image(f, "output", out, 4, width, height);
    if (guided) {
        d.image(f, "albedo", albedo, 3, width, height);
        d.image(f, "normal", normal, 3, width, height);
    } else if (d.color_guided) {  // never leave OIDN pointing at the last call's guides
        d.lib->oidnUnsetFilterImage(f, "albedo");
        d.lib->oidnUnsetFilterImage(f, "normal");
    }
    d.color_guided = guided;
    d.lib->oidnSetFilterBool(f, "hdr", true);
    d.lib->oidnSetFilterBool(f, "srgb", false);
    d.lib->oidnSetFilterBool(f, "cleanAux", guided && prefilter);
    if (!d.run(f, cancel, "color")) return false;
    const size_t n = size_t(width) * size_t(height);
    for (size_t i = 0; i < n; ++i) out[i * 4 + 3] = color[i * 4 + 3];  // alpha is not denoised (Cycles)
    return true;
}

}  // namespace stbvh::python

// A progressive render on its own native thread that Python polls: render_start(...) returns a RenderSession.
// The thread reads the images, makes the renderer and renders; no Python runs on it (Blender's main thread
// may run Python without the GIL inside its operators, e.g. undo, so any Python on another thread can corrupt
// the interpreter). It publishes each pass's resolved film under a mutex; latest() copies it into numpy on
// the caller's thread. With `denoise`, the same thread denoises the full image with OpenImageDenoise's C API
// (oidn_library.h) from the start sample on, spaced, and latest() returns the newest denoised image.

#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "bindings.h"
#include "oidn_library.h"
#include "render_setup.h"

namespace py = pybind11;

namespace stbvh::python {
namespace {

/// Viewport Denoise of a session (stbvh.rendering.render_start's `denoise`, checked there): OIDN after the
/// start sample, then spaced, as viewport_denoise.py decides.
struct DenoiseOptions {
    std::string library;        ///< path of libOpenImageDenoise (pyoidn's bundled one)
    int start_sample = 1;       ///< the first image denoised has at least this many samples (or all of them)
    bool prefilter = false;     ///< the guides denoised first (Cycles' "Accurate"); false: as they are ("Fast")
    double min_interval = 0.0;  ///< seconds of rendering between two denoised images at least
    double interval_factor = 0.0;  ///< ... and at least this many times the last OIDN call
};

using Clock = std::chrono::steady_clock;

/// One renderer, refined pass by pass on a native thread until it finishes or is stopped.
class RenderSession {
   public:
    RenderSession(RenderSetup setup, std::vector<std::pair<int, int>> coarse, std::optional<DenoiseOptions> denoise)
        : setup_(std::move(setup)), coarse_(std::move(coarse)), denoise_(std::move(denoise)) {
        thread_ = std::thread([this] { run(); });
    }
    ~RenderSession() { stop(); }
    RenderSession(const RenderSession&) = delete;
    RenderSession& operator=(const RenderSession&) = delete;

    /// Ask the thread to stop after the tiles its current pass has started or OIDN's next progress step, and
    /// join it.
    void stop() {
        stop_ = true;
        if (thread_.joinable()) thread_.join();
    }
    bool done() const { return done_.load(); }

    /// (version, combined float32 [h, w, 4] rows top-down or None before the first pass, fraction of the full
    /// image's samples done); a coarse pass's image is smaller, with fraction 0. `denoised`: the newest
    /// denoised image once there is one (its version changes only with a new denoised image); else the newest
    /// pass as rendered (its version counts the passes).
    py::tuple latest(bool denoised) const {
        std::lock_guard<std::mutex> lock(mutex_);
        if (denoised && !denoised_.empty())
            return py::make_tuple(version_, to_array(denoised_, images_.height, images_.width, 4), denoised_fraction_);
        py::object image = py::none();
        if (passes_ > 0) image = to_array(images_.combined, images_.height, images_.width, 4);
        return py::make_tuple(denoised ? version_ : passes_, image, fraction_);
    }
    /// The denoising guides of the latest pass ({"albedo", "normal"} float32 [H, W, 3]), None without them.
    py::object features() const {
        std::lock_guard<std::mutex> lock(mutex_);
        if (passes_ == 0 || images_.denoising_albedo.empty()) return py::none();
        py::dict d;
        d["albedo"] = to_array(images_.denoising_albedo, images_.height, images_.width, 3);
        d["normal"] = to_array(images_.denoising_normal, images_.height, images_.width, 3);
        return d;
    }
    int samples() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return samples_;
    }
    /// What stopped the render early (an image that cannot be read, out of memory), or None.
    py::object error() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return error_.empty() ? py::object(py::none()) : py::object(py::str(error_));
    }
    /// Why the image is not denoised (OIDN does not load, or failed), or None; the render goes on without it.
    py::object denoise_error() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return denoise_error_.empty() ? py::object(py::none()) : py::object(py::str(denoise_error_));
    }
    /// Samples of the newest denoised image (0 before the first).
    int denoised_samples() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return denoised_samples_;
    }
    /// Seconds of each OIDN call that made a denoised image (its count: the denoised images made).
    std::vector<double> denoise_seconds() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return denoise_seconds_;
    }

   private:
    /// Render `r` in passes until it finishes or stop(), publishing each pass; `full`: the final image (its
    /// samples and fraction are reported, and it is denoised), else a coarse pass.
    void refine(render::Renderer& r, bool full) {
        while (!stop_ && !r.finished()) {
            r.render_pass(samples_per_pass(r, setup_.pass_seconds), setup_.pass_seconds, &stop_);
            render::RenderImages img = r.resolve(full && setup_.settings.integrator.denoising_features);
            {
                std::lock_guard<std::mutex> lock(mutex_);
                images_ = std::move(img);
                ++passes_;
                if (denoised_.empty()) ++version_;
                if (full) {
                    fraction_ = r.progress();
                    samples_ = r.samples_done();
                }
            }
            if (full && denoise_due(r)) denoise_latest();
        }
    }

    /// Whether the pass just published is to be denoised: at or past the start sample (or the last sample,
    /// when fewer), OIDN usable, and the first, the last, or the spacing after the previous one.
    bool denoise_due(const render::Renderer& r) const {
        if (!denoise_ || denoise_failed_ || stop_) return false;
        if (r.samples_done() < std::min(denoise_->start_sample, r.samples_target()) && !r.finished()) return false;
        if (!last_denoise_ || r.finished()) return true;
        const double since = std::chrono::duration<double>(Clock::now() - *last_denoise_).count();
        return since >= std::max(denoise_->min_interval, denoise_->interval_factor * last_denoise_seconds_);
    }

    /// Denoise the published pass (only this thread writes images_, so it is read without the lock) and
    /// publish the result; an OIDN that does not load or fails is reported and denoising ends.
    void denoise_latest() {
        const render::RenderImages& img = images_;
        const bool guided = !img.denoising_albedo.empty();
        try {
            if (!denoiser_) denoiser_ = std::make_unique<OidnDenoiser>(load_oidn(denoise_->library));
            std::vector<float> out(img.combined.size());
            const auto t0 = Clock::now();
            const bool ok = denoiser_->denoise(img.combined.data(), guided ? img.denoising_albedo.data() : nullptr,
                                               guided ? img.denoising_normal.data() : nullptr, img.width, img.height,
                                               denoise_->prefilter, out.data(), &stop_);
            const auto t1 = Clock::now();
            if (!ok) return;  // stopped
            last_denoise_ = t1;
            last_denoise_seconds_ = std::chrono::duration<double>(t1 - t0).count();
            std::lock_guard<std::mutex> lock(mutex_);
            denoised_ = std::move(out);
            ++version_;
            denoised_fraction_ = fraction_;
            denoised_samples_ = samples_;
            denoise_seconds_.push_back(last_denoise_seconds_);
        } catch (const OidnError& e) {
            fail_denoise(e.what());
        } catch (const std::bad_alloc&) {
            fail_denoise("out of memory while denoising");
        }
    }

    /// Report `why` and end denoising: latest() returns the passes as rendered again (not a stale denoised one).
    void fail_denoise(const std::string& why) {
        denoise_failed_ = true;
        denoiser_.reset();
        std::lock_guard<std::mutex> lock(mutex_);
        denoise_error_ = why;
        if (!denoised_.empty()) {
            denoised_.clear();
            ++version_;
        }
    }

    void run() {
        try {
            for (const auto& [w, h] : coarse_) {  // one sample each, smallest first (Cycles' resolution divider)
                if (stop_) break;
                refine(*setup_.make_preview_renderer(w, h), false);
            }
            if (!stop_) {
                renderer_ = setup_.make_renderer();  // reads the images: here, off the caller's thread
                refine(*renderer_, true);
            }
        } catch (const std::bad_alloc&) {
            std::lock_guard<std::mutex> lock(mutex_);
            error_ = "out of memory in the render set-up or a pass";
        } catch (const std::exception& e) {
            std::lock_guard<std::mutex> lock(mutex_);
            error_ = e.what();
        }
        denoiser_.reset();  // the OIDN device and filters, released on the thread that used them
        done_ = true;
    }

    RenderSetup setup_;
    std::vector<std::pair<int, int>> coarse_;  ///< (width, height) of the coarse passes before the full image
    std::optional<DenoiseOptions> denoise_;
    std::unique_ptr<render::Renderer> renderer_;
    std::atomic<bool> stop_{false}, done_{false};
    // the session thread's own denoising state
    std::unique_ptr<OidnDenoiser> denoiser_;
    bool denoise_failed_ = false;
    std::optional<Clock::time_point> last_denoise_;  ///< when the last denoised image was made
    double last_denoise_seconds_ = 0.0;
    // published under mutex_
    mutable std::mutex mutex_;
    render::RenderImages images_;
    uint64_t passes_ = 0;   ///< passes published (latest(denoised=False)'s version)
    uint64_t version_ = 0;  ///< changes of what latest() returns: passes until the first denoised image, then those
    double fraction_ = 0.0;
    int samples_ = 0;
    std::string error_;
    std::vector<float> denoised_;  ///< [h][w][4] the newest denoised image of the full resolution, or empty
    double denoised_fraction_ = 0.0;
    int denoised_samples_ = 0;
    std::vector<double> denoise_seconds_;
    std::string denoise_error_;
    std::thread thread_;
};

/// The `denoise` dict (checked by stbvh/rendering.py) or None.
std::optional<DenoiseOptions> read_denoise(const py::object& obj) {
    if (obj.is_none()) return std::nullopt;
    if (!py::isinstance<py::dict>(obj)) throw py::value_error("denoise must be None or a dict");
    const py::dict d = obj.cast<py::dict>();
    DenoiseOptions o;
    try {
        o.library = d["library"].cast<std::string>();
        o.start_sample = d["start_sample"].cast<int>();
        o.prefilter = d["prefilter"].cast<bool>();
        o.min_interval = d["min_interval"].cast<double>();
        o.interval_factor = d["interval_factor"].cast<double>();
    } catch (const py::error_already_set&) {
        throw py::value_error("denoise needs library, start_sample, prefilter, min_interval and interval_factor");
    } catch (const py::cast_error&) {
        throw py::value_error("denoise: a value has the wrong type");
    }
    if (o.start_sample < 1) throw py::value_error("denoise start_sample must be >= 1");
    if (!(o.min_interval >= 0.0) || !(o.interval_factor >= 0.0))
        throw py::value_error("denoise min_interval and interval_factor must be >= 0");
    return o;
}

}  // namespace

void bind_render_session(py::module_& m) {
    py::class_<RenderSession>(m, "RenderSession", py::module_local(),
                              "A progressive render on a native thread (stbvh.rendering.render_start); dropping it "
                              "stops the render.")
        .def_property_readonly("done", &RenderSession::done, "Whether the render has ended (finished or stopped).")
        .def_property_readonly("samples", &RenderSession::samples, "Samples every pixel has so far.")
        .def_property_readonly("error", &RenderSession::error, "What ended the render early, or None.")
        .def_property_readonly("denoise_error", &RenderSession::denoise_error,
                               "Why the image is not denoised (OIDN does not load or failed), or None.")
        .def_property_readonly("denoised_samples", &RenderSession::denoised_samples,
                               "Samples of the newest denoised image (0 before the first).")
        .def_property_readonly("denoise_seconds", &RenderSession::denoise_seconds,
                               "Seconds of each OIDN call that made a denoised image.")
        .def("latest", &RenderSession::latest, py::arg("denoised") = true,
             "(version, combined float32 [H, W, 4] rows top-down or None, fraction of the samples done): the\n"
             "newest denoised image once there is one (denoised=False: the newest pass as rendered).")
        .def("features", &RenderSession::features,
             "The latest pass's denoising guides {albedo, normal} (settings denoising_features), or None.")
        .def("stop", &RenderSession::stop, py::call_guard<py::gil_scoped_release>(),
             "Stop after the current pass (or OIDN's next progress step) and join the thread.");
    m.def(
        "render_start",
        [](const py::object& accel, const py::dict& camera, const py::object& transforms, const py::object& base_color,
           const py::object& emission, const py::object& lights, const py::dict& settings,
           const py::object& shutter_curve, const py::object& normals, const py::object& closures,
           const py::object& textures, const py::object& uvs, const py::object& environment,
           const py::object& attributes, const std::vector<std::pair<int, int>>& coarse, const py::object& denoise) {
            for (const auto& [w, h] : coarse)
                if (w < 1 || h < 1 || w > 65536 || h > 65536)
                    throw py::value_error("coarse sizes must be 1 to 65536 pixels a side, got " + std::to_string(w) +
                                          " x " + std::to_string(h));
            std::optional<DenoiseOptions> options = read_denoise(denoise);
            return std::make_unique<RenderSession>(setup_render(accel, camera, transforms, base_color, emission, lights,
                                                                settings, shutter_curve, normals, closures, textures,
                                                                uvs, environment, attributes),
                                                   coarse, std::move(options));
        },
        py::arg("accel"), py::arg("camera"), py::arg("transforms"), py::arg("base_color"), py::arg("emission"),
        py::arg("lights"), py::arg("settings"), py::arg("shutter_curve") = py::none(), py::arg("normals") = py::none(),
        py::arg("closures") = py::none(), py::arg("textures") = py::none(), py::arg("uvs") = py::none(),
        py::arg("environment") = py::none(), py::arg("attributes") = py::none(),
        py::arg("coarse") = std::vector<std::pair<int, int>>{}, py::arg("denoise") = py::none(),
        "render_native's arguments but progress: start the render on a native thread and return its RenderSession\n"
        "(use stbvh.rendering.render_start, which checks its arguments). coarse: (width, height) of one-sample\n"
        "passes rendered first (the viewport's start resolution divider). denoise: None or {library, start_sample,\n"
        "prefilter, min_interval, interval_factor}: OIDN on the session's thread.");
}

}  // namespace stbvh::python

// Binding of oidn_library: stbvh._native.oidn_denoise(library, color, albedo, normal, prefilter), the render
// session's denoiser on one image (stbvh.denoise.denoise_native checks the arguments; tests compare it with the
// pyoidn path of stbvh.denoise.denoise).

#include <string>

#include "bindings.h"
#include "oidn_library.h"

namespace py = pybind11;

namespace stbvh::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

FloatArray image(const py::object& obj, const char* name, int channels, py::ssize_t h, py::ssize_t w) {
    FloatArray a = FloatArray::ensure(obj);
    if (!a || a.ndim() != 3 || a.shape(2) != channels || (h >= 0 && (a.shape(0) != h || a.shape(1) != w)))
        throw py::value_error(std::string(name) + " must be float32 [H, W, " + std::to_string(channels) +
                              "] like the colour image");
    return a;
}

py::array_t<float> oidn_denoise(const std::string& library, const py::object& color_obj, const py::object& albedo_obj,
                                const py::object& normal_obj, bool prefilter) {
    const FloatArray color = image(color_obj, "color", 4, -1, -1);
    const py::ssize_t h = color.shape(0), w = color.shape(1);
    if (h < 1 || w < 1) throw py::value_error("color must not be empty");
    if (albedo_obj.is_none() != normal_obj.is_none()) throw py::value_error("albedo and normal go together");
    FloatArray albedo, normal;
    if (!albedo_obj.is_none()) {
        albedo = image(albedo_obj, "albedo", 3, h, w);
        normal = image(normal_obj, "normal", 3, h, w);
    }
    py::array_t<float> out({h, w, py::ssize_t(4)});
    const float* a = albedo_obj.is_none() ? nullptr : albedo.data();
    const float* n = normal_obj.is_none() ? nullptr : normal.data();
    float* o = out.mutable_data();
    std::string error;
    {
        py::gil_scoped_release release;
        try {
            OidnDenoiser denoiser(load_oidn(library));
            denoiser.denoise(color.data(), a, n, int(w), int(h), prefilter, o, nullptr);
        } catch (const OidnError& e) {
            error = e.what();
        }
    }
    if (!error.empty()) throw std::runtime_error(error);
    return out;
}

}  // namespace

void bind_oidn(py::module_& m) {
    m.def("oidn_denoise", &oidn_denoise, py::arg("library"), py::arg("color"), py::arg("albedo") = py::none(),
          py::arg("normal") = py::none(), py::arg("prefilter") = true,
          "Denoise float32 RGBA [H, W, 4] with the OIDN library at `library` (guides RGB [H, W, 3], both or\n"
          "neither), as the render session does; RuntimeError with OIDN's or the loader's message.");
}

}  // namespace stbvh::python

// Binding of the renderer: stbvh._native.render_native(...) and write_image(...). The Python wrapper
// (stbvh/rendering.py) checks and converts the user dicts; this file converts the checked arrays,
// runs progressive passes with the GIL released and calls progress(fraction, image) between passes.

#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <string>
#include <thread>
#include <tuple>
#include <utility>

#include "bindings.h"
#include "render_setup.h"
#include "stbvh/render/image_io.h"
#include "stbvh/render/linear_texture_copy.h"
#include "stbvh/render/renderer.h"

namespace py = pybind11;

namespace stbvh::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

/// Floats per packed light row (layout documented in rendering.py, `_LIGHT_FIELDS`).
constexpr int kLightRow = 34;

[[noreturn]] void fail(const std::string& msg) { throw py::value_error(msg); }

template <typename T>
T get(const py::dict& d, const char* key) {
    if (!d.contains(key)) fail(std::string("missing key '") + key + "'");
    try {
        return d[key].cast<T>();
    } catch (const py::cast_error&) {
        fail(std::string("bad value for '") + key + "'");
    }
}

/// The camera's parameters and transforms (checked: render::Camera(params, transforms) makes it).
std::pair<render::CameraParams, std::vector<render::Affine>> read_camera(const py::dict& cam, const FloatArray& tf) {
    if (tf.ndim() != 3 || tf.shape(1) != 4 || tf.shape(2) != 4 || tf.shape(0) < 1)
        fail("camera transforms must have shape [steps, 4, 4]");
    render::CameraParams p;
    const std::string type = get<std::string>(cam, "type");
    if (type == "perspective") p.type = render::CameraType::Perspective;
    else if (type == "orthographic") p.type = render::CameraType::Orthographic;
    else fail("camera type must be 'perspective' or 'orthographic', got '" + type + "'");
    const std::string fit = get<std::string>(cam, "sensor_fit");
    if (fit == "AUTO") p.sensor_fit = render::SensorFit::Auto;
    else if (fit == "HORIZONTAL") p.sensor_fit = render::SensorFit::Horizontal;
    else if (fit == "VERTICAL") p.sensor_fit = render::SensorFit::Vertical;
    else fail("camera sensor_fit must be AUTO, HORIZONTAL or VERTICAL, got '" + fit + "'");
    p.lens_mm = get<float>(cam, "lens_mm");
    p.sensor_width = get<float>(cam, "sensor_width");
    p.sensor_height = get<float>(cam, "sensor_height");
    p.shift_x = get<float>(cam, "shift_x");
    p.shift_y = get<float>(cam, "shift_y");
    p.clip_start = get<float>(cam, "clip_start");
    p.clip_end = get<float>(cam, "clip_end");
    p.ortho_scale = get<float>(cam, "ortho_scale");
    p.width = get<int>(cam, "width");
    p.height = get<int>(cam, "height");
    p.pixel_aspect_x = get<float>(cam, "pixel_aspect_x");
    p.pixel_aspect_y = get<float>(cam, "pixel_aspect_y");
    p.aperture_size = get<float>(cam, "aperture_size");
    p.focus_distance = get<float>(cam, "focus_distance");
    p.aperture_blades = get<int>(cam, "aperture_blades");
    p.aperture_rotation = get<float>(cam, "aperture_rotation");
    p.aperture_ratio = get<float>(cam, "aperture_ratio");
    std::vector<render::Affine> steps(size_t(tf.shape(0)));
    const float* d = tf.data();
    for (size_t s = 0; s < steps.size(); ++s)
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) steps[s].m[r][c] = d[s * 16 + r * 4 + c];
    render::Camera check(p, steps);  // throws std::invalid_argument on what it cannot use
    return {p, steps};
}

render::MaterialTable read_materials(const FloatArray& base, const FloatArray& emission) {
    if (base.ndim() != 2 || base.shape(1) != 3) fail("materials base_color must have shape [M, 3]");
    if (emission.ndim() != 2 || emission.shape(1) != 3 || emission.shape(0) != base.shape(0))
        fail("materials emission must have shape [M, 3] like base_color");
    render::MaterialTable t;
    t.materials.resize(size_t(base.shape(0)));
    for (size_t i = 0; i < t.materials.size(); ++i) {
        t.materials[i].base_color = {base.data()[i * 3], base.data()[i * 3 + 1], base.data()[i * 3 + 2]};
        t.materials[i].emission = {emission.data()[i * 3], emission.data()[i * 3 + 1], emission.data()[i * 3 + 2]};
    }
    return t;
}

Vec3f vec3(const py::dict& d, const char* key) {
    const std::vector<float> v = get<std::vector<float>>(d, key);
    if (v.size() != 3) fail(std::string("closure '") + key + "' must have 3 values");
    return {v[0], v[1], v[2]};
}

/// Floats per op of a flat texture program (layout in stbvh/closures.py, `_OP_FIELDS`).
constexpr size_t kOpFloats = 21;

/// A texture program from a flat list: [out register, op0 (kOpFloats floats), op1, ...] from `at`.
render::TextureProgram read_program(const std::vector<float>& v, size_t at) {
    render::TextureProgram p;
    p.out = int(v[at]);
    if ((v.size() - at - 1) % kOpFloats != 0) fail("texture program: ops must have " + std::to_string(kOpFloats) + " floats");
    for (size_t i = at + 1; i + kOpFloats <= v.size(); i += kOpFloats) {
        const float* o = v.data() + i;
        render::TextureOp op;
        op.code = render::TexOpCode(uint8_t(o[0]));
        op.sub = uint8_t(o[1]);
        op.dst = int8_t(o[2]);
        op.a = int8_t(o[3]);
        op.b = int8_t(o[4]);
        op.c = int8_t(o[5]);
        op.clamp = o[6] != 0.0f;
        op.index = int32_t(o[7]);
        op.count = int32_t(o[8]);
        for (int k = 0; k < 12; ++k) op.f[size_t(k)] = o[9 + k];
        p.ops.push_back(op);
    }
    return p;
}

/// Closure lists (already checked and completed by rendering.normalize_materials): one list of
/// dicts per material, replacing that material's two-colour form when not empty.
void read_closures(const py::object& obj, render::MaterialTable& t) {
    if (obj.is_none()) return;
    const py::list mats = obj.cast<py::list>();
    if (mats.size() != t.materials.size()) fail("materials closures: one list per material needed");
    for (size_t i = 0; i < mats.size(); ++i) {
        render::Material& m = t.materials[i];
        for (const py::handle h : mats[i].cast<py::list>()) {
            const py::dict d = h.cast<py::dict>();
            render::ClosureDesc c;
            const int kind = get<int>(d, "kind");
            if (kind < 0 || kind > int(render::ClosureKind::PrincipledV2)) fail("closure kind out of range");
            c.kind = render::ClosureKind(kind);
            c.weight = vec3(d, "weight");
            c.color = vec3(d, "color");
            c.roughness = get<float>(d, "roughness");
            c.ior = get<float>(d, "ior");
            c.strength = get<float>(d, "strength");
            c.metallic = get<float>(d, "metallic");
            c.specular = get<float>(d, "specular");
            c.specular_tint = get<float>(d, "specular_tint");
            c.transmission = get<float>(d, "transmission");
            c.transmission_roughness = get<float>(d, "transmission_roughness");
            c.emission = vec3(d, "emission");
            c.alpha = get<float>(d, "alpha");
            c.sheen = get<float>(d, "sheen");
            c.sheen_tint = get<float>(d, "sheen_tint");
            c.clearcoat = get<float>(d, "clearcoat");
            c.clearcoat_roughness = get<float>(d, "clearcoat_roughness");
            c.subsurface = get<float>(d, "subsurface");
            c.subsurface_color = vec3(d, "subsurface_color");
            c.specular_tint_color = vec3(d, "specular_tint_color");
            c.sheen_tint_color = vec3(d, "sheen_tint_color");
            c.sheen_roughness = get<float>(d, "sheen_roughness");
            c.coat_ior = get<float>(d, "coat_ior");
            c.coat_tint = vec3(d, "coat_tint");
            c.multiscatter = get<bool>(d, "multiscatter");
            c.height_correlated = get<bool>(d, "height_correlated");
            c.sharp = get<bool>(d, "sharp");
            for (const auto& in : get<std::vector<std::vector<float>>>(d, "inputs")) {
                if (in.size() < 2) fail("closure inputs must be [param, out register, ops...]");
                render::TextureInput ti;
                ti.param = render::ClosureParam(int(in[0]));
                ti.program = read_program(in, 1);
                c.inputs.push_back(std::move(ti));
            }
            for (const auto& f : get<std::vector<std::vector<float>>>(d, "factors")) {
                if (f.size() < 2) fail("closure factors must be [invert, out register, ops...]");
                render::WeightFactor wf;
                wf.invert = f[0] != 0.0f;
                wf.program = read_program(f, 1);
                c.factors.push_back(std::move(wf));
            }
            m.closures.push_back(c);
        }
        if (!m.closures.empty()) m.emission = render::closure_emission(m.closures);
    }
}

/// Textures (checked by rendering.normalize_materials): dicts path, srgb, interpolation, extension.
std::vector<render::TextureDesc> read_textures(const py::object& obj) {
    std::vector<render::TextureDesc> descs;
    if (obj.is_none()) return descs;
    for (const py::handle h : obj.cast<py::list>()) {
        const py::dict d = h.cast<py::dict>();
        render::TextureDesc t;
        t.path = get<std::string>(d, "path");
        t.srgb = get<bool>(d, "srgb");
        t.interpolation = render::TextureInterpolation(get<int>(d, "interpolation"));
        t.extension = render::TextureExtension(get<int>(d, "extension"));
        descs.push_back(t);
    }
    return descs;
}

/// Corner UVs {geometry id: float [P, 3, 2]}.
std::vector<render::CornerAttributes> read_uvs(const py::object& obj, const Scene& scene) {
    std::vector<render::CornerAttributes> out;
    if (obj.is_none()) return out;
    if (!py::isinstance<py::dict>(obj)) fail("uvs must be a dict {geometry id: float [P, 3, 2]}");
    for (auto item : obj.cast<py::dict>()) {
        int64_t gid = -1;
        try {
            gid = item.first.cast<int64_t>();
        } catch (const py::cast_error&) {
            fail("uvs keys must be geometry ids (int)");
        }
        const std::string name = "uvs[" + std::to_string(gid) + "]";
        if (gid < 0 || size_t(gid) >= scene.geometries.size()) fail(name + ": no such geometry");
        const MotionGeometry& g = scene.geometries[size_t(gid)];
        if (g.type != GeometryType::Triangles) fail(name + ": geometry is not a triangle mesh");
        FloatArray a = FloatArray::ensure(item.second);
        if (!a || a.ndim() != 3 || a.shape(0) != py::ssize_t(g.num_prims) || a.shape(1) != 3 || a.shape(2) != 2)
            fail(name + " must have shape [" + std::to_string(g.num_prims) + ", 3, 2]");
        if (out.size() <= size_t(gid)) out.resize(size_t(gid) + 1);
        const float* d = a.data();
        for (py::ssize_t i = 0; i < a.size(); ++i)
            if (!std::isfinite(d[i])) fail(name + " must be finite: element " + std::to_string(i / 6));
        out[size_t(gid)].uv.assign(d, d + a.size());
    }
    return out;
}

/// Corner attributes {geometry id: float [P, 3, C]} into the per-geometry entries of `out`.
void read_attributes(const py::object& obj, const Scene& scene, std::vector<render::CornerAttributes>& out) {
    if (obj.is_none()) return;
    if (!py::isinstance<py::dict>(obj)) fail("attributes must be a dict {geometry id: float [P, 3, C]}");
    for (auto item : obj.cast<py::dict>()) {
        int64_t gid = -1;
        try {
            gid = item.first.cast<int64_t>();
        } catch (const py::cast_error&) {
            fail("attributes keys must be geometry ids (int)");
        }
        const std::string name = "attributes[" + std::to_string(gid) + "]";
        if (gid < 0 || size_t(gid) >= scene.geometries.size()) fail(name + ": no such geometry");
        const MotionGeometry& g = scene.geometries[size_t(gid)];
        if (g.type != GeometryType::Triangles) fail(name + ": geometry is not a triangle mesh");
        FloatArray a = FloatArray::ensure(item.second);
        if (!a || a.ndim() != 3 || a.shape(0) != py::ssize_t(g.num_prims) || a.shape(1) != 3 || a.shape(2) < 1)
            fail(name + " must have shape [" + std::to_string(g.num_prims) + ", 3, C >= 1]");
        if (out.size() <= size_t(gid)) out.resize(size_t(gid) + 1);
        const float* d = a.data();
        for (py::ssize_t i = 0; i < a.size(); ++i)
            if (!std::isfinite(d[i])) fail(name + " must be finite: element " + std::to_string(i));
        out[size_t(gid)].channels = int(a.shape(2));
        out[size_t(gid)].attributes.assign(d, d + a.size());
    }
}

std::vector<render::Light> read_lights(const FloatArray& rows) {
    if (rows.ndim() != 2 || rows.shape(1) != kLightRow)
        fail("lights must be packed as [K, " + std::to_string(kLightRow) + "]");
    std::vector<render::Light> out;
    for (py::ssize_t i = 0; i < rows.shape(0); ++i) {
        const float* r = rows.data() + i * kLightRow;
        render::Light l;
        const int type = int(r[0]);
        if (type < 0 || type > 5) fail("lights[" + std::to_string(i) + "]: bad packed type");
        l.type = render::LightType(type);
        l.strength = {r[1], r[2], r[3]};
        l.position = {r[4], r[5], r[6]};
        l.direction = {r[7], r[8], r[9]};
        l.axis_u = {r[10], r[11], r[12]};
        l.axis_v = {r[13], r[14], r[15]};
        l.radius = r[16];
        l.spot_size = r[17];
        l.spot_blend = r[18];
        l.angle = r[19];
        l.spread = r[20];
        l.visible_camera = r[21] != 0.0f;
        l.cycles4 = r[22] != 0.0f;
        l.sphere = r[23] != 0.0f;
        l.normalize = r[24] != 0.0f;
        for (int k = 0; k < 9; ++k) l.spot_inverse[k] = r[25 + k];
        for (float x : l.spot_inverse)
            if (!std::isfinite(x)) fail("lights[" + std::to_string(i) + "]: the spot's inverse matrix must be finite");
        out.push_back(l);
    }
    return out;
}

std::vector<render::CornerNormals> read_normals(const py::object& obj, const Scene& scene) {
    std::vector<render::CornerNormals> out;
    if (obj.is_none()) return out;
    if (!py::isinstance<py::dict>(obj)) fail("normals must be a dict {geometry id: float [P, 3, 3] or [steps, P, 3, 3]}");
    for (auto item : obj.cast<py::dict>()) {
        int64_t gid = -1;
        try {
            gid = item.first.cast<int64_t>();
        } catch (const py::cast_error&) {
            fail("normals keys must be geometry ids (int)");
        }
        const std::string name = "normals[" + std::to_string(gid) + "]";
        if (gid < 0 || size_t(gid) >= scene.geometries.size())
            fail(name + ": no such geometry (the scene has " + std::to_string(scene.geometries.size()) + ")");
        const MotionGeometry& g = scene.geometries[size_t(gid)];
        if (g.type != GeometryType::Triangles) fail(name + ": geometry is not a triangle mesh");
        FloatArray a = FloatArray::ensure(item.second);
        if (!a) fail(name + " must be a float array");
        if (a.ndim() == 3) a = a.reshape({py::ssize_t(1), a.shape(0), a.shape(1), a.shape(2)});
        if (a.ndim() != 4 || a.shape(1) != py::ssize_t(g.num_prims) || a.shape(2) != 3 || a.shape(3) != 3)
            fail(name + " must have shape [" + std::to_string(g.num_prims) + ", 3, 3] or [steps, " +
                 std::to_string(g.num_prims) + ", 3, 3]");
        if (a.shape(0) != 1 && a.shape(0) != py::ssize_t(g.steps))
            fail(name + ": steps must be 1 or the geometry's " + std::to_string(g.steps) + ", got " +
                 std::to_string(a.shape(0)));
        if (out.size() <= size_t(gid)) out.resize(size_t(gid) + 1);
        render::CornerNormals& cn = out[size_t(gid)];
        cn.steps = uint32_t(a.shape(0));
        cn.normals.resize(size_t(a.size() / 3));
        const float* d = a.data();
        for (size_t i = 0; i < cn.normals.size(); ++i) {
            if (!std::isfinite(d[3 * i]) || !std::isfinite(d[3 * i + 1]) || !std::isfinite(d[3 * i + 2]))
                fail(name + " must be finite: element " + std::to_string(i / 3) + " corner " + std::to_string(i % 3));
            cn.normals[i] = {d[3 * i], d[3 * i + 1], d[3 * i + 2]};
        }
    }
    return out;
}


}  // namespace

RenderSetup setup_render(const py::object& accel_obj, const py::dict& cam, const py::object& transforms,
                         const py::object& base_color, const py::object& emission, const py::object& light_rows,
                         const py::dict& settings, const py::object& shutter_curve, const py::object& normals_obj,
                         const py::object& closures, const py::object& textures_obj, const py::object& uvs_obj,
                         const py::object& env_obj, const py::object& attributes_obj) {
    RenderSetup out;
    AccelHandle* handle = nullptr;
    try {
        handle = &accel_obj.cast<AccelHandle&>();
    } catch (const py::cast_error&) {
        fail("accel must be an stbvh.Accel (from Scene.build)");
    }
    if (!handle->accel) fail("accel is empty");
    out.accel = handle->accel;
    try {
        std::tie(out.camera, out.camera_transforms) = read_camera(cam, FloatArray::ensure(transforms));
    } catch (const std::invalid_argument& e) {
        fail(e.what());
    }
    out.materials = read_materials(FloatArray::ensure(base_color), FloatArray::ensure(emission));
    read_closures(closures, out.materials);
    out.lights = read_lights(FloatArray::ensure(light_rows));
    out.normals = read_normals(normals_obj, handle->accel->scene());
    out.textures = read_textures(textures_obj);
    // off: no linear copies and point lookups only (as Cycles); the renderer still carries the camera rays'
    // differentials, which Bump nodes need for Cycles' offsets
    out.linear_mips = get<bool>(settings, "texture_differentials");
    out.uvs = read_uvs(uvs_obj, handle->accel->scene());
    read_attributes(attributes_obj, handle->accel->scene(), out.uvs);
    if (!env_obj.is_none()) {
        const py::dict d = env_obj.cast<py::dict>();
        render::TextureDesc t;
        t.path = get<std::string>(d, "path");
        t.srgb = get<bool>(d, "srgb");
        t.interpolation = render::TextureInterpolation(get<int>(d, "interpolation"));
        t.extension = render::TextureExtension::Repeat;
        const std::vector<float> R = get<std::vector<float>>(d, "rotation");
        if (R.size() != 9) fail("environment rotation must be 3x3");
        out.environment = t;
        std::copy(R.begin(), R.end(), out.environment_rotation.begin());
    }

    render::RenderSettings& s = out.settings;
    s.samples = get<int>(settings, "samples");
    s.adaptive_threshold = get<float>(settings, "adaptive_threshold");
    s.adaptive_min_samples = get<int>(settings, "adaptive_min_samples");
    s.adaptive_bright_linear = get<bool>(settings, "adaptive_bright_linear");
    s.time_limit = get<double>(settings, "time_limit");
    s.seed = uint32_t(get<int64_t>(settings, "seed") & 0xFFFFFFFFLL);
    s.threads = get<int>(settings, "threads");
    if (s.threads == 0) s.threads = handle->threads;
    s.filter = render::parse_filter_type(get<std::string>(settings, "filter"));
    s.filter_width = get<float>(settings, "filter_width");
    s.aovs = get<bool>(settings, "aovs");
    s.integrator.denoising_features = get<bool>(settings, "denoising_features");
    s.texture_differentials = true;  // the differentials (Bump's offsets); "texture_differentials" filters the
                                     // image lookups over them or not (read_textures)
    s.integrator.max_bounces = get<int>(settings, "max_bounces");
    s.integrator.diffuse_bounces = get<int>(settings, "diffuse_bounces");
    s.integrator.glossy_bounces = get<int>(settings, "glossy_bounces");
    s.integrator.transmission_bounces = get<int>(settings, "transmission_bounces");
    s.integrator.transparent_bounces = get<int>(settings, "transparent_bounces");
    s.integrator.clamp_direct = get<float>(settings, "clamp_direct");
    s.integrator.clamp_indirect = get<float>(settings, "clamp_indirect");
    s.integrator.filter_glossy = get<float>(settings, "filter_glossy");
    s.integrator.caustics_reflective = get<bool>(settings, "caustics_reflective");
    s.integrator.caustics_refractive = get<bool>(settings, "caustics_refractive");
    s.integrator.light_threshold = get<float>(settings, "light_threshold");
    s.integrator.film_transparent = get<bool>(settings, "film_transparent");
    s.integrator.tilt_diffuse_normals = get<bool>(settings, "tilt_diffuse_normals");
    s.integrator.microfacet_bump_shadowing = get<bool>(settings, "microfacet_bump_shadowing");
    s.integrator.terminator_offset = get<float>(settings, "shadow_terminator_geometry_offset");
    out.pass_seconds = get<double>(settings, "pass_seconds");
    s.rolling_shutter = get<bool>(settings, "rolling_shutter");
    s.rolling_shutter_duration = get<float>(settings, "rolling_shutter_duration");
    if (!shutter_curve.is_none()) {
        FloatArray c = FloatArray::ensure(shutter_curve);
        s.shutter_curve.assign(c.data(), c.data() + c.size());
    }

    const py::object memory_limit = settings.contains("memory_limit") ? py::object(settings["memory_limit"]) : py::none();
    check_render_memory(*handle->accel, get<int>(cam, "width"), get<int>(cam, "height"), s.aovs,
                        s.integrator.denoising_features, read_memory_limit(memory_limit));
    out.width = get<int>(cam, "width");
    out.height = get<int>(cam, "height");
    return out;
}

namespace {

/// The renderer of `setup`'s parts (copied or moved by the caller) with `camera`, `settings` and its images read.
template <typename Parts>
std::unique_ptr<render::Renderer> make_from(const RenderSetup& setup, Parts&& parts, const render::CameraParams& camera,
                                            const render::RenderSettings& settings, double& texture_seconds) {
    const auto t0 = std::chrono::steady_clock::now();
    render::TextureSet texture_set;
    try {
        texture_set = render::TextureSet(std::forward<Parts>(parts).textures, 256.0f, setup.linear_mips,
                                         setup.linear_mips);
    } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("materials ") + e.what());
    }
    std::shared_ptr<const render::EnvironmentMap> world;
    if (setup.environment) {
        try {
            world = std::make_shared<render::EnvironmentMap>(*setup.environment, setup.environment_rotation.data(),
                                                             Vec3f(1.0f));
        } catch (const std::invalid_argument& e) {
            throw std::invalid_argument(std::string("lights: world ") + e.what());
        }
    }
    texture_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return std::make_unique<render::Renderer>(setup.accel, render::Camera(camera, setup.camera_transforms),
                                              std::forward<Parts>(parts).materials, std::forward<Parts>(parts).lights,
                                              settings, std::forward<Parts>(parts).normals, std::move(texture_set),
                                              std::forward<Parts>(parts).uvs, world);
}

}  // namespace

std::unique_ptr<render::Renderer> RenderSetup::make_renderer() {
    copies_before = render::linear_texture_copy_times();
    return make_from(*this, std::move(*this), camera, settings, texture_seconds);
}

std::unique_ptr<render::Renderer> RenderSetup::make_preview_renderer(int width, int height) const {
    render::CameraParams small = camera;
    small.width = width;
    small.height = height;
    render::RenderSettings one = settings;
    one.samples = 1;
    one.adaptive_threshold = 0.0f;
    one.time_limit = 0.0;
    one.aovs = false;
    one.integrator.denoising_features = false;
    double seconds = 0.0;
    return make_from(*this, *this, small, one, seconds);
}

int samples_per_pass(const render::Renderer& r, double pass_seconds) {
    const double done = r.progress() * r.samples_target();
    if (done > 0.0 && r.seconds() > 0.0) return int(std::clamp(pass_seconds * done / r.seconds(), 1.0, 1024.0));
    return 1;
}

py::array_t<float> to_array(const std::vector<float>& v, int h, int w, int c) {
    if (v.size() != size_t(h) * size_t(w) * size_t(c))
        fail("image of " + std::to_string(v.size()) + " values is not " + std::to_string(h) + " x " +
             std::to_string(w) + " x " + std::to_string(c));
    std::vector<py::ssize_t> shape{h, w};
    if (c > 1) shape.push_back(c);
    py::array_t<float> a(shape);
    std::copy(v.begin(), v.end(), a.mutable_data());
    return a;
}

namespace {

/// One render pass, on this thread without the GIL or on its own thread (no Python on it). rethrow() passes on
/// what it threw; out of memory becomes Python's MemoryError.
class RenderPass {
   public:
    /// Runs the pass here and now, the GIL released meanwhile.
    static void run(render::Renderer& r, int count, double seconds) {
        RenderPass pass;
        {
            py::gil_scoped_release release;
            pass.render(r, count, seconds);
        }
        pass.rethrow();
    }
    /// Starts the pass on a thread of its own; join() waits for it.
    void start(render::Renderer& r, int count, double seconds) {
        thread_ = std::thread([this, &r, count, seconds] { render(r, count, seconds); });
    }
    RenderPass() = default;
    RenderPass(const RenderPass&) = delete;
    RenderPass& operator=(const RenderPass&) = delete;
    /// Stops and joins a pass still running, so the thread never outlives the renderer.
    ~RenderPass() {
        stop();
        join();
    }

    /// Ends the pass after the tiles it has started.
    void stop() { stop_ = true; }
    /// Waits for the pass (without the GIL).
    void join() {
        if (!thread_.joinable()) return;
        py::gil_scoped_release release;
        thread_.join();
    }
    /// Throws what the pass threw (with the GIL).
    void rethrow() {
        if (!error_) return;
        try {
            std::rethrow_exception(std::exchange(error_, nullptr));
        } catch (const std::bad_alloc&) {
            raise_out_of_memory("render pass");
        }
    }

   private:
    void render(render::Renderer& r, int count, double seconds) {
        try {
            r.render_pass(count, seconds, &stop_);
        } catch (...) {
            error_ = std::current_exception();
        }
    }
    std::atomic<bool> stop_{false};
    std::exception_ptr error_;
    std::thread thread_;
};

py::dict render_native(const py::object& accel_obj, const py::dict& cam, const py::object& transforms,
                       const py::object& base_color, const py::object& emission, const py::object& light_rows,
                       const py::dict& settings, const py::object& shutter_curve, const py::object& progress,
                       const py::object& normals_obj, const py::object& closures, const py::object& textures_obj,
                       const py::object& uvs_obj, const py::object& env_obj, const py::object& attributes_obj) {
    RenderSetup setup = setup_render(accel_obj, cam, transforms, base_color, emission, light_rows, settings,
                                     shutter_curve, normals_obj, closures, textures_obj, uvs_obj, env_obj,
                                     attributes_obj);
    std::unique_ptr<render::Renderer> renderer;
    try {
        renderer = setup.make_renderer();
    } catch (const std::invalid_argument& e) {
        fail(e.what());
    } catch (const std::bad_alloc&) {
        raise_out_of_memory("render setup (film and light tables)");
    }
    render::Renderer* r = renderer.get();
    const double pass_seconds = setup.pass_seconds, texture_seconds = setup.texture_seconds;
    const render::LinearCopyTimes copies_before = setup.copies_before;
    const bool aovs = setup.settings.aovs, denoising_features = setup.settings.integrator.denoising_features;
    const int W = get<int>(cam, "width"), H = get<int>(cam, "height");
    bool cancelled = false;
    const auto stops = [](const py::object& ret) { return !ret.is_none() && !py::bool_(ret); };
    if (progress.is_none()) {
        while (!r->finished()) {
            RenderPass::run(*r, samples_per_pass(*r, pass_seconds), pass_seconds);
            if (PyErr_CheckSignals() != 0) throw py::error_already_set();  // Ctrl-C in scripts and the CLI
        }
    } else if (!r->finished()) {
        // Each pass's callback runs while the next pass renders, so the render threads do not wait for Python
        // and Blender's image updates. Only the last pass's callback (fraction 1) runs alone.
        RenderPass::run(*r, samples_per_pass(*r, pass_seconds), pass_seconds);
        while (true) {
            if (PyErr_CheckSignals() != 0) throw py::error_already_set();
            const render::RenderImages img = r->resolve(false);
            const float fraction = float(r->progress());
            const bool more = !r->finished();
            RenderPass next;
            if (more) next.start(*r, samples_per_pass(*r, pass_seconds), pass_seconds);
            const py::object ret = progress(fraction, to_array(img.combined, H, W, 4));  // raising: ~RenderPass stops it
            if (stops(ret)) next.stop();
            next.join();
            next.rethrow();
            if (stops(ret)) {
                cancelled = r->progress() < 1.0;
                break;
            }
            if (!more) break;
        }
    }
    const render::RenderImages img = r->resolve(aovs || denoising_features);
    py::dict out;
    out["combined"] = to_array(img.combined, H, W, 4);
    out["sample_count"] = to_array(img.sample_count, H, W, 1);
    if (aovs) {
        out["depth"] = to_array(img.depth, H, W, 1);
        out["normal"] = to_array(img.normal, H, W, 3);
        out["albedo"] = to_array(img.albedo, H, W, 3);
    }
    if (denoising_features) {
        out["denoising_albedo"] = to_array(img.denoising_albedo, H, W, 3);
        out["denoising_normal"] = to_array(img.denoising_normal, H, W, 3);
    }
    py::dict stats;
    stats["samples"] = r->samples_done();
    double total = 0.0;
    for (float c : img.sample_count) total += c;
    stats["mean_samples"] = img.sample_count.empty() ? 0.0 : total / double(img.sample_count.size());
    stats["seconds"] = r->seconds();
    stats["rays"] = r->rays_traced();
    stats["mrays_per_second"] = r->seconds() > 0 ? double(r->rays_traced()) / r->seconds() * 1e-6 : 0.0;
    stats["cancelled"] = cancelled;
    stats["threads"] = r->concurrency();
    stats["texture_seconds"] = texture_seconds;  // reading the images and finding or making their linear copies
    const render::LinearCopyTimes copies = render::linear_texture_copy_times();
    py::dict tex;
    tex["key"] = copies.key - copies_before.key;
    tex["find"] = copies.find - copies_before.find;
    tex["decode"] = copies.decode - copies_before.decode;
    tex["cell_means"] = copies.cell_means - copies_before.cell_means;
    tex["make_texture"] = copies.make_texture - copies_before.make_texture;
    tex["made"] = copies.made - copies_before.made;
    tex["found_on_disk"] = copies.found_on_disk - copies_before.found_on_disk;
    tex["found_in_process"] = copies.found_in_process - copies_before.found_in_process;
    stats["texture_copies"] = tex;  // this render's linear copies (linear_texture_copy.h)
    out["stats"] = stats;
    return out;
}

void write_image_native(const std::string& path, const py::object& image) {
    FloatArray a = FloatArray::ensure(image);
    if (!a) fail("image must be a float array");
    int c = 1;
    if (a.ndim() == 3) c = int(a.shape(2));
    else if (a.ndim() != 2) fail("image must have shape [height, width] or [height, width, channels]");
    if (c < 1 || c > 4) fail("image must have 1 to 4 channels, got " + std::to_string(c));
    if (a.shape(0) < 1 || a.shape(1) < 1) fail("image must not be empty");
    const int h = int(a.shape(0)), w = int(a.shape(1));
    try {
        py::gil_scoped_release release;
        render::write_image(path, a.data(), w, h, c);
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(std::string(e.what()));
    }
}

py::array_t<float> read_image_native(const std::string& path) {
    int w = 0, h = 0, c = 0;
    std::vector<float> px;
    {
        py::gil_scoped_release release;
        try {
            px = render::read_image(path, w, h, c);
        } catch (const std::runtime_error& e) {
            py::gil_scoped_acquire acquire;
            throw py::value_error(e.what());
        }
    }
    py::array_t<float> a({py::ssize_t(h), py::ssize_t(w), py::ssize_t(c)});
    std::copy(px.begin(), px.end(), a.mutable_data());
    return a;
}

}  // namespace

void bind_render(py::module_& m) {
    m.def("render_native", &render_native, py::arg("accel"), py::arg("camera"), py::arg("transforms"),
          py::arg("base_color"), py::arg("emission"), py::arg("lights"), py::arg("settings"),
          py::arg("shutter_curve") = py::none(), py::arg("progress") = py::none(), py::arg("normals") = py::none(),
          py::arg("closures") = py::none(), py::arg("textures") = py::none(), py::arg("uvs") = py::none(),
          py::arg("environment") = py::none(), py::arg("attributes") = py::none(),
          "Progressive path-traced render (use stbvh.render, which checks its arguments). Returns a dict:\n"
          "combined float32 [H, W, 4] (rows top-down), optional depth/normal/albedo, denoising_albedo/denoising_normal,\n"
          "stats.");
    m.def("write_image", &write_image_native, py::arg("path"), py::arg("image"),
          "Write float32 [H, W, C] (rows top-down) with OpenImageIO: float formats (.exr) keep linear values,\n"
          "8-bit formats (.png) get sRGB-encoded colour.");
    m.def("read_image", &read_image_native, py::arg("path"),
          "Read an image with OpenImageIO as float32 [H, W, C], rows top-down, values as stored (no colour\n"
          "conversion: 8-bit files come back as encoded values / 255).");
}

}  // namespace stbvh::python

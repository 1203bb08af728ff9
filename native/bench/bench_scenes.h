#pragma once
/// \file Benchmark scenes (deterministic, synthetic) and the incoherent rays traced through them.
///
/// - `mixed_scene`: about 300k triangles in ten deforming meshes (tori and bumpy blobs) with 2, 3, 9, 17 and 33
///   steps moving along curved paths (rotations about random axes, orbits, travelling deformation waves; the
///   more steps, the more turns: 0.05 turns at 2 steps up to ~1.25 turns at 33, as an artist would sample), plus
///   a static ground grid: the "300k triangles with mixed step counts and curved motion".
/// - `crowd_scene`: 200 walkers (a ~1.5k-triangle body each) with 2 to 6 steps walking along arcs with a gait
///   wave, one 33-step hero (~20k triangles) spinning and deforming in the middle, and a static ground: the
///   paper's case where a per-segment BVH pays for the hero's 32 segments with every walker.
/// - `herd_scene`: a real model, a glTF binary with morph-target animation (../shared/scenes/Horse.glb): 200
///   galloping copies with 2 to 6 steps on arcs and a 33-step hero (parsed by the small reader below).
/// - `make_surface_rays`: incoherent rays from random points on random primitives (interpolated to the ray
///   time), in uniformly random directions, at uniformly random times.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "random_scene.h"
#include "stbvh/math/ray.h"
#include "stbvh/motion/scene.h"

namespace stbvh::bench {

/// Where the incoherent rays of a scene start.
enum class RayOrigin {
    Surface,  ///< at a random point of a random primitive (rays from inside the scene)
    Outside,  ///< on a sphere three scene radii around the scene, aimed at a random point of its bounds
    Centre,   ///< at the centre of the scene's bounds, uniform directions
    Interior, ///< at a uniformly random point of the scene's bounds, uniform directions (rays from empty space inside)
};

/// A named benchmark scene.
struct BenchScene {
    std::string name;                    ///< short name for the table
    std::string description;             ///< one line: what is in it
    std::shared_ptr<const Scene> scene;  ///< the geometry
    RayOrigin origin = RayOrigin::Surface;  ///< where its incoherent rays start
};

/// Object-space triangle mesh with a per-vertex direction used by deformation waves.
struct MeshData {
    std::vector<Vec3f> points, normals;
    std::vector<uint32_t> indices;
};

/// Torus around the y axis: major radius R, minor radius r, nu x nv quads (2 * nu * nv triangles).
inline MeshData make_torus(float R, float r, int nu, int nv) {
    MeshData m;
    const float two_pi = 6.2831853f;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const float a = two_pi * float(i) / float(nu), b = two_pi * float(j) / float(nv);
            const Vec3f n(std::cos(a) * std::cos(b), std::sin(b), std::sin(a) * std::cos(b));
            m.points.push_back(Vec3f(std::cos(a) * R, 0.0f, std::sin(a) * R) + n * r);
            m.normals.push_back(n);
        }
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const uint32_t a = uint32_t(i * nv + j), b = uint32_t(((i + 1) % nu) * nv + j),
                           c = uint32_t(((i + 1) % nu) * nv + (j + 1) % nv), d = uint32_t(i * nv + (j + 1) % nv);
            m.indices.insert(m.indices.end(), {a, b, c, a, c, d});
        }
    return m;
}

/// A bumpy ellipsoid (UV sphere, nu around x nv from pole to pole, 2 * nu * (nv - 1) triangles), scaled per axis.
inline MeshData make_blob(float radius, int nu, int nv, Vec3f scale, float bump, uint32_t seed) {
    MeshData m;
    std::mt19937 rng(seed);
    const float f1 = test::uniform(rng, 2.0f, 5.0f), f2 = test::uniform(rng, 2.0f, 5.0f), ph = test::uniform(rng, 0.0f, 6.28f);
    const float two_pi = 6.2831853f, pi = 3.14159265f;
    for (int j = 0; j <= nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const float th = pi * float(j) / float(nv), phi = two_pi * float(i) / float(nu);
            const Vec3f n(std::sin(th) * std::cos(phi), std::cos(th), std::sin(th) * std::sin(phi));
            const float r = radius * (1.0f + bump * std::sin(f1 * phi + ph) * std::sin(f2 * th));
            m.points.push_back(n * r * scale);
            m.normals.push_back(n);
        }
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const uint32_t a = uint32_t(j * nu + i), b = uint32_t(j * nu + (i + 1) % nu), c = b + uint32_t(nu),
                           d = a + uint32_t(nu);
            if (j > 0) m.indices.insert(m.indices.end(), {a, b, c});            // skip the degenerate pole rows
            if (j < nv - 1) m.indices.insert(m.indices.end(), {a, c, d});
        }
    return m;
}

/// A flat square grid in the y = 0 plane: half size h, m x m quads.
inline MeshData make_ground(float h, int m) {
    MeshData d;
    for (int j = 0; j <= m; ++j)
        for (int i = 0; i <= m; ++i) {
            d.points.push_back(Vec3f((float(i) / m * 2 - 1) * h, 0.0f, (float(j) / m * 2 - 1) * h));
            d.normals.push_back(Vec3f(0, 1, 0));
        }
    for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i) {
            const uint32_t a = uint32_t(j * (m + 1) + i), b = a + 1, c = a + uint32_t(m + 1), dd = c + 1;
            d.indices.insert(d.indices.end(), {a, b, dd, a, dd, c});
        }
    return d;
}

/// Curved motion of one mesh over its normalized lifetime u in [0, 1]: a deformation wave along the vertex
/// directions travelling over the surface, then a rotation about `spin_axis` through the object's origin,
/// then an orbit (circle through the start point) and the placement at `center`.
struct CurvedMotion {
    Vec3f center, spin_axis{0, 1, 0}, orbit_e1{1, 0, 0}, orbit_e2{0, 0, 1}, wave_dir{1, 0, 0};
    float spin_turns = 0, orbit_radius = 0, orbit_turns = 0, wave_amp = 0, wave_freq = 1, wave_turns = 1;

    Vec3f operator()(Vec3f p, Vec3f n, float u) const {
        const float two_pi = 6.2831853f;
        const Vec3f q = p + n * (wave_amp * std::sin(wave_freq * dot(p, wave_dir) - two_pi * wave_turns * u));
        const float oa = two_pi * orbit_turns * u;
        const Vec3f orbit = (orbit_e1 * (std::cos(oa) - 1.0f) + orbit_e2 * std::sin(oa)) * orbit_radius;
        return test::rotate(q, spin_axis, two_pi * spin_turns * u) + center + orbit;
    }
};

/// A finalized triangle geometry: `mesh` moved by `motion` at `steps` equidistant times over [0, 1].
inline MotionGeometry moving_mesh(const MeshData& mesh, const CurvedMotion& motion, uint32_t steps) {
    MotionGeometry g;
    g.type = GeometryType::Triangles;
    g.steps = steps;
    g.num_vertices = uint32_t(mesh.points.size());
    g.num_prims = uint32_t(mesh.indices.size() / 3);
    g.indices = mesh.indices;
    g.positions.resize(size_t(steps) * g.num_vertices);
    for (uint32_t k = 0; k < steps; ++k) {
        const float u = steps > 1 ? float(k) / float(steps - 1) : 0.0f;
        for (uint32_t v = 0; v < g.num_vertices; ++v)
            g.positions[size_t(k) * g.num_vertices + v] = motion(mesh.points[v], mesh.normals[v], u);
    }
    g.finalize();
    return g;
}

/// About 300k triangles: ten deforming meshes with 2, 3, 9, 17 and 33 steps on curved paths, and a static ground.
inline BenchScene mixed_scene(uint32_t seed = 1) {
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    const uint32_t step_counts[] = {2, 3, 9, 17, 33};
    for (int i = 0; i < 10; ++i) {
        const MeshData mesh = i % 2 == 0 ? make_torus(2.0f, 0.6f, 180, 80)                       // 28,800 triangles
                                         : make_blob(1.8f, 160, 91, Vec3f(1.0f, 1.3f, 0.8f), 0.15f, seed * 31 + i);  // 28,800
        // The motion an artist would sample at this many steps: curvier (more turns) with more steps.
        const uint32_t steps = step_counts[i % 5];
        const float curviness = float(steps - 1) / 32.0f;  // 1/32 .. 1
        CurvedMotion m;
        m.center = Vec3f(test::uniform(rng, -7, 7), test::uniform(rng, 1.5f, 6.0f), test::uniform(rng, -7, 7));
        m.spin_axis = test::random_unit(rng);
        m.spin_turns = (0.05f + 1.2f * curviness) * test::uniform(rng, 0.7f, 1.3f) * (i % 3 == 0 ? -1.0f : 1.0f);
        const Vec3f on = test::random_unit(rng);
        m.orbit_e1 = normalize(cross(on, std::fabs(on.x) < 0.9f ? Vec3f(1, 0, 0) : Vec3f(0, 1, 0)));
        m.orbit_e2 = cross(on, m.orbit_e1);
        m.orbit_radius = test::uniform(rng, 0.5f, 2.0f);
        m.orbit_turns = 0.02f + 0.5f * curviness;
        m.wave_dir = test::random_unit(rng);
        m.wave_amp = test::uniform(rng, 0.05f, 0.25f);
        m.wave_freq = test::uniform(rng, 1.0f, 3.0f);
        m.wave_turns = 0.1f + 2.0f * curviness;
        scene->geometries.push_back(moving_mesh(mesh, m, steps));
    }
    scene->geometries.push_back(moving_mesh(make_ground(14.0f, 40), CurvedMotion{}, 1));  // 3,200 triangles, static
    return {"mixed300k", "10 deforming meshes (tori, blobs) x 28.8k tris, steps 2/3/9/17/33, curved motion + static ground",
            scene};
}

/// A crowd: 200 walkers (~1.5k triangles, 2 to 6 steps) on arcs, one 33-step hero (~20k triangles), static ground.
inline BenchScene crowd_scene(uint32_t seed = 2) {
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    const MeshData body = make_blob(0.5f, 32, 25, Vec3f(0.8f, 1.8f, 0.6f), 0.12f, 77);  // 1,536 triangles
    for (int w = 0; w < 200; ++w) {
        const int row = w / 20, col = w % 20;
        CurvedMotion m;
        // Walk along an arc: a rotation about a vertical axis through a pivot beside the walker.
        const float pivot_dist = test::uniform(rng, 3.0f, 10.0f), angle = test::uniform(rng, 0.15f, 0.6f);
        const Vec3f start(float(col) * 2.2f - 21.0f + test::uniform(rng, -0.4f, 0.4f), 0.9f,
                          float(row) * 2.2f - 11.0f + test::uniform(rng, -0.4f, 0.4f));
        m.center = start;
        m.spin_axis = Vec3f(0, 1, 0);
        m.spin_turns = angle / 6.2831853f * (w % 2 ? 1.0f : -1.0f);
        m.orbit_e1 = Vec3f(1, 0, 0);  // the orbit follows the same arc as the heading
        m.orbit_e2 = Vec3f(0, 0, w % 2 ? -1.0f : 1.0f);
        m.orbit_radius = pivot_dist;
        m.orbit_turns = angle / 6.2831853f;
        m.wave_dir = Vec3f(0, 1, 0);  // gait: a wave running up the body
        m.wave_amp = 0.06f;
        m.wave_freq = 4.0f;
        m.wave_turns = 1.0f + float(w % 3);
        scene->geometries.push_back(moving_mesh(body, m, 2 + uint32_t(w % 5)));  // 2..6 steps
    }
    CurvedMotion hero;
    hero.center = Vec3f(0, 4.0f, 0);
    hero.spin_axis = normalize(Vec3f(0.3f, 1.0f, 0.2f));
    hero.spin_turns = 2.0f;
    hero.orbit_radius = 2.0f;
    hero.orbit_turns = 1.0f;
    hero.wave_dir = normalize(Vec3f(1, 1, 0));
    hero.wave_amp = 0.35f;
    hero.wave_freq = 2.0f;
    hero.wave_turns = 3.0f;
    scene->geometries.push_back(moving_mesh(make_blob(2.5f, 140, 73, Vec3f(1.0f, 1.2f, 1.0f), 0.2f, 5), hero, 33));
    scene->geometries.push_back(moving_mesh(make_ground(30.0f, 40), CurvedMotion{}, 1));
    return {"crowd", "200 walkers x 1.5k tris with 2-6 steps on arcs, 1 hero 20k tris with 33 steps, static ground", scene};
}

// ---------------------------------------------------------------------------------------------------------------
// A real model: a glTF 2.0 binary (.glb) mesh with morph-target animation (e.g. ../shared/scenes/Horse.glb).
// Just enough glTF for that: the first primitive of the first mesh (POSITION, indices, morph-target POSITION
// deltas) and the first animation channel on "weights" with LINEAR or STEP interpolation.

namespace gltf {

/// A minimal JSON value (objects, arrays, numbers, strings, booleans, null).
struct Json {
    enum Type { Null, Bool, Number, String, Array, Object } type = Null;
    double number = 0;
    std::string string;
    std::vector<Json> items;                              ///< array elements
    std::vector<std::pair<std::string, Json>> members;    ///< object members in file order
    /// Member `key` of an object, or nullptr.
    const Json* get(const std::string& key) const {
        for (const auto& m : members) if (m.first == key) return &m.second;
        return nullptr;
    }
    /// Element i of an array, or nullptr.
    const Json* at(size_t i) const { return type == Array && i < items.size() ? &items[i] : nullptr; }
    /// Integer value of member `key` (or `fallback`).
    long long integer(const std::string& key, long long fallback = -1) const {
        const Json* v = get(key);
        return v && v->type == Number ? (long long)v->number : fallback;
    }
};

/// Recursive-descent parser; throws std::runtime_error on malformed input.
class JsonParser {
   public:
    explicit JsonParser(const std::string& text) : s_(text) {}
    Json parse() {
        Json v = value();
        skip();
        if (i_ != s_.size()) fail("trailing characters");
        return v;
    }

   private:
    [[noreturn]] void fail(const char* what) const {
        throw std::runtime_error(std::string("json: ") + what + " at offset " + std::to_string(i_));
    }
    void skip() { while (i_ < s_.size() && std::isspace((unsigned char)s_[i_])) ++i_; }
    bool eat(char c) { skip(); if (i_ < s_.size() && s_[i_] == c) { ++i_; return true; } return false; }
    std::string str() {
        if (!eat('"')) fail("expected string");
        std::string out;
        while (i_ < s_.size() && s_[i_] != '"') {
            char c = s_[i_++];
            if (c == '\\' && i_ < s_.size()) {
                const char e = s_[i_++];
                if (e == 'u') { i_ += 4; out += '?'; continue; }  // names only: non-ASCII is not needed
                c = e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e == 'b' ? '\b' : e == 'f' ? '\f' : e;
            }
            out += c;
        }
        if (i_++ >= s_.size()) fail("unterminated string");
        return out;
    }
    Json value() {
        skip();
        if (i_ >= s_.size()) fail("unexpected end");
        Json v;
        const char c = s_[i_];
        if (c == '{') {
            ++i_;
            v.type = Json::Object;
            if (eat('}')) return v;
            do {
                std::string k = str();
                if (!eat(':')) fail("expected ':'");
                v.members.emplace_back(std::move(k), value());
            } while (eat(','));
            if (!eat('}')) fail("expected '}'");
        } else if (c == '[') {
            ++i_;
            v.type = Json::Array;
            if (eat(']')) return v;
            do v.items.push_back(value()); while (eat(','));
            if (!eat(']')) fail("expected ']'");
        } else if (c == '"') {
            v.type = Json::String;
            v.string = str();
        } else if (s_.compare(i_, 4, "true") == 0) { v.type = Json::Bool; v.number = 1; i_ += 4; }
        else if (s_.compare(i_, 5, "false") == 0) { v.type = Json::Bool; i_ += 5; }
        else if (s_.compare(i_, 4, "null") == 0) { i_ += 4; }
        else {
            char* end = nullptr;
            v.type = Json::Number;
            v.number = std::strtod(s_.c_str() + i_, &end);
            if (end == s_.c_str() + i_) fail("unexpected character");
            i_ = size_t(end - s_.c_str());
        }
        return v;
    }
    const std::string& s_;
    size_t i_ = 0;
};

/// A mesh with morph targets and its weight animation.
struct MorphMesh {
    std::vector<Vec3f> base;                  ///< rest positions
    std::vector<std::vector<Vec3f>> targets;  ///< per target: position deltas
    std::vector<uint32_t> indices;            ///< 3 per triangle
    std::vector<float> key_times;             ///< animation keyframe times (seconds)
    std::vector<float> key_weights;           ///< [keys * targets]
    bool step_interpolation = false;

    /// Positions at animation time `seconds` (clamped to the keyframes; LINEAR or STEP weights).
    std::vector<Vec3f> positions_at(float seconds) const {
        std::vector<float> w(targets.size(), 0.0f);
        if (!key_times.empty()) {
            const size_t K = key_times.size(), T = targets.size();
            size_t k = 0;
            while (k + 1 < K && key_times[k + 1] <= seconds) ++k;
            const float t0 = key_times[k], t1 = k + 1 < K ? key_times[k + 1] : t0;
            float f = t1 > t0 ? std::min(1.0f, std::max(0.0f, (seconds - t0) / (t1 - t0))) : 0.0f;
            if (step_interpolation) f = 0.0f;
            const size_t k1 = std::min(k + 1, K - 1);
            for (size_t j = 0; j < T; ++j) w[j] = key_weights[k * T + j] * (1.0f - f) + key_weights[k1 * T + j] * f;
        }
        std::vector<Vec3f> p = base;
        for (size_t j = 0; j < targets.size(); ++j)
            if (w[j] != 0.0f)
                for (size_t v = 0; v < p.size(); ++v) p[v] += targets[j][v] * w[j];
        return p;
    }
    /// Length of the animation in seconds.
    float duration() const { return key_times.empty() ? 0.0f : key_times.back(); }
};

/// Load the first mesh primitive and its morph-weight animation from a .glb; throws std::runtime_error.
inline MorphMesh load_glb_morph_mesh(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error("glb: cannot open " + path);
    const std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    auto u32 = [&](size_t off) {
        if (off + 4 > data.size()) throw std::runtime_error("glb: truncated " + path);
        uint32_t v;
        std::memcpy(&v, data.data() + off, 4);
        return v;
    };
    if (u32(0) != 0x46546C67u) throw std::runtime_error("glb: not a binary glTF: " + path);
    const uint32_t json_len = u32(12);
    if (u32(16) != 0x4E4F534Au) throw std::runtime_error("glb: first chunk is not JSON");
    const Json doc = JsonParser(data.substr(20, json_len)).parse();
    const size_t bin_off = 20 + json_len + 8;
    if (u32(20 + json_len + 4) != 0x004E4942u) throw std::runtime_error("glb: second chunk is not BIN");
    const Json* accessors = doc.get("accessors");
    const Json* views = doc.get("bufferViews");
    if (!accessors || !views) throw std::runtime_error("glb: no accessors");
    // Read accessor `a` as floats (components per element in `comps`) or as integers.
    auto read = [&](long long a, int& comps) {
        const Json* acc = accessors->at(size_t(a));
        if (!acc) throw std::runtime_error("glb: bad accessor index");
        const Json* view = views->at(size_t(acc->integer("bufferView")));
        if (!view) throw std::runtime_error("glb: accessor without bufferView");
        const std::string type = acc->get("type") ? acc->get("type")->string : "";
        comps = type == "VEC3" ? 3 : type == "VEC2" ? 2 : type == "VEC4" ? 4 : 1;
        const long long count = acc->integer("count", 0), ctype = acc->integer("componentType");
        const size_t csize = ctype == 5126 || ctype == 5125 ? 4 : ctype == 5123 || ctype == 5122 ? 2 : 1;
        const size_t stride = size_t(view->integer("byteStride", 0)) ? size_t(view->integer("byteStride", 0)) : csize * comps;
        const size_t base = bin_off + size_t(view->integer("byteOffset", 0)) + size_t(acc->integer("byteOffset", 0));
        std::vector<double> out(size_t(count) * comps);
        for (long long e = 0; e < count; ++e)
            for (int c = 0; c < comps; ++c) {
                const size_t off = base + size_t(e) * stride + size_t(c) * csize;
                if (off + csize > data.size()) throw std::runtime_error("glb: accessor out of the BIN chunk");
                if (ctype == 5126) { float v; std::memcpy(&v, data.data() + off, 4); out[size_t(e) * comps + c] = v; }
                else if (ctype == 5125) out[size_t(e) * comps + c] = u32(off);
                else if (ctype == 5123) { uint16_t v; std::memcpy(&v, data.data() + off, 2); out[size_t(e) * comps + c] = v; }
                else if (ctype == 5121) out[size_t(e) * comps + c] = (unsigned char)data[off];
                else throw std::runtime_error("glb: unsupported component type");
            }
        return out;
    };
    auto vec3s = [&](long long a) {
        int comps = 0;
        const std::vector<double> v = read(a, comps);
        if (comps != 3) throw std::runtime_error("glb: expected VEC3");
        std::vector<Vec3f> p(v.size() / 3);
        for (size_t i = 0; i < p.size(); ++i) p[i] = Vec3f(float(v[3 * i]), float(v[3 * i + 1]), float(v[3 * i + 2]));
        return p;
    };
    const Json* meshes = doc.get("meshes");
    const Json* prim = meshes && meshes->at(0) && meshes->at(0)->get("primitives") ? meshes->at(0)->get("primitives")->at(0) : nullptr;
    if (!prim || !prim->get("attributes")) throw std::runtime_error("glb: no mesh primitive");
    MorphMesh m;
    m.base = vec3s(prim->get("attributes")->integer("POSITION"));
    if (prim->integer("indices") >= 0) {
        int comps = 0;
        for (double i : read(prim->integer("indices"), comps)) m.indices.push_back(uint32_t(i));
    } else {
        for (uint32_t i = 0; i < m.base.size(); ++i) m.indices.push_back(i);
    }
    m.indices.resize(m.indices.size() / 3 * 3);
    if (const Json* targets = prim->get("targets"))
        for (const Json& t : targets->items) m.targets.push_back(vec3s(t.integer("POSITION")));
    const Json* anims = doc.get("animations");
    if (anims && anims->at(0) && !m.targets.empty()) {
        const Json& anim = *anims->at(0);
        for (const Json& ch : anim.get("channels")->items) {
            const Json* target = ch.get("target");
            if (!target || !target->get("path") || target->get("path")->string != "weights") continue;
            const Json* sampler = anim.get("samplers")->at(size_t(ch.integer("sampler")));
            const std::string interp = sampler->get("interpolation") ? sampler->get("interpolation")->string : "LINEAR";
            if (interp == "CUBICSPLINE") break;  // not needed for the models used here
            int comps = 0;
            for (double t : read(sampler->integer("input"), comps)) m.key_times.push_back(float(t));
            for (double w : read(sampler->integer("output"), comps)) m.key_weights.push_back(float(w));
            m.step_interpolation = interp == "STEP";
            if (m.key_weights.size() != m.key_times.size() * m.targets.size()) { m.key_times.clear(); m.key_weights.clear(); }
            break;
        }
    }
    return m;
}

}  // namespace gltf

/// A herd of a real model: `count` copies of the glTF morph-animated mesh at `path` (e.g. Horse.glb, 984
/// triangles, gallop by 15 morph targets), each galloping (morph weights sampled over part of the cycle) along an
/// arc with 2 to 6 steps, plus one 33-step hero copy, larger, over a whole gallop cycle while turning, plus
/// a static ground. Throws std::runtime_error if the file cannot be read.
inline BenchScene herd_scene(const std::string& path, int count = 200, uint32_t seed = 3) {
    const gltf::MorphMesh horse = gltf::load_glb_morph_mesh(path);
    BBox3f rest;
    for (const Vec3f& p : horse.base) rest.extend(p);
    const float scale = 2.0f / std::max(1e-6f, reduce_max(rest.size()));  // about 2 units long
    const Vec3f offset(-rest.center().x, -rest.lower.y, -rest.center().z);
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    auto add = [&](uint32_t steps, float phase, float cycle_fraction, float size, const CurvedMotion& motion) {
        MotionGeometry g;
        g.type = GeometryType::Triangles;
        g.steps = steps;
        g.num_vertices = uint32_t(horse.base.size());
        g.num_prims = uint32_t(horse.indices.size() / 3);
        g.indices = horse.indices;
        g.positions.resize(size_t(steps) * g.num_vertices);
        for (uint32_t k = 0; k < steps; ++k) {
            const float u = steps > 1 ? float(k) / float(steps - 1) : 0.0f;
            float seconds = horse.duration() * (phase + cycle_fraction * u);
            seconds = std::fmod(seconds, std::max(horse.duration(), 1e-6f));
            const std::vector<Vec3f> p = horse.positions_at(seconds);
            for (uint32_t v = 0; v < g.num_vertices; ++v)
                g.positions[size_t(k) * g.num_vertices + v] = motion((p[v] + offset) * (scale * size), Vec3f(0.0f), u);
        }
        g.finalize();
        scene->geometries.push_back(std::move(g));
    };
    for (int h = 0; h < count; ++h) {
        const int row = h / 20, col = h % 20;
        CurvedMotion m;
        const float pivot = test::uniform(rng, 4.0f, 12.0f), angle = test::uniform(rng, 0.1f, 0.4f);
        m.center = Vec3f(float(col) * 2.4f - 23.0f + test::uniform(rng, -0.3f, 0.3f), 0.0f,
                         float(row) * 2.4f - 12.0f + test::uniform(rng, -0.3f, 0.3f));
        m.spin_axis = Vec3f(0, 1, 0);
        m.spin_turns = angle / 6.2831853f * (h % 2 ? 1.0f : -1.0f);
        m.orbit_e1 = Vec3f(1, 0, 0);
        m.orbit_e2 = Vec3f(0, 0, h % 2 ? -1.0f : 1.0f);
        m.orbit_radius = pivot;
        m.orbit_turns = angle / 6.2831853f;
        add(2 + uint32_t(h % 5), test::uniform(rng, 0.0f, 1.0f), 0.25f, 1.0f, m);
    }
    CurvedMotion hero;
    hero.center = Vec3f(0.0f, 0.0f, 16.0f);
    hero.spin_axis = Vec3f(0, 1, 0);
    hero.spin_turns = 0.5f;
    hero.orbit_e1 = Vec3f(1, 0, 0);
    hero.orbit_e2 = Vec3f(0, 0, 1);
    hero.orbit_radius = 4.0f;
    hero.orbit_turns = 0.5f;
    add(33, 0.0f, 1.0f, 4.0f, hero);
    scene->geometries.push_back(moving_mesh(make_ground(30.0f, 40), CurvedMotion{}, 1));
    return {"herd", "glTF " + path.substr(path.find_last_of('/') + 1) + ": " + std::to_string(count) +
                        " galloping copies (morph targets) with 2-6 steps on arcs, 1 hero (4x) with 33 steps, static ground",
            scene};
}

/// A static mesh geometry (one step): `mesh` rotated by `angle` about `axis`, then moved to `offset`.
inline MotionGeometry static_mesh(const MeshData& mesh, Vec3f offset, Vec3f axis, float angle) {
    MotionGeometry g = moving_mesh(mesh, CurvedMotion{}, 1);
    for (Vec3f& p : g.positions) p = test::rotate(p, axis, angle) + offset;
    return g;
}

/// Static: 20 tori of 10,000 triangles each (200k), randomly placed and oriented, overlapping in places.
inline BenchScene static_tori_scene(uint32_t seed = 4) {
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    const MeshData torus = make_torus(2.0f, 0.5f, 100, 50);  // 10,000 triangles
    for (int i = 0; i < 20; ++i) {
        const Vec3f c(test::uniform(rng, -8, 8), test::uniform(rng, -4, 4), test::uniform(rng, -8, 8));
        scene->geometries.push_back(static_mesh(torus, c, test::random_unit(rng), test::uniform(rng, 0.0f, 6.28f)));
    }
    return {"static_tori", "static: 20 tori x 10k tris (200k), random placement and orientation", scene};
}

/// Static: 100k small overlapping triangles in a cube.
inline BenchScene static_soup_scene(uint32_t seed = 5) {
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(test::triangle_soup(100000, 5.0f, 0.25f, seed));
    return {"static_soup", "static: 100k small overlapping triangles (size 0.25) in a cube of side 10", scene};
}

/// Static: 50k long thin triangles (length 1-4, width 0.01-0.04) in random directions in a cube of side 10: the
/// case where every triangle's box is mostly empty space and object splits overlap (where SBVH spatial splits pay).
inline BenchScene static_slivers_scene(uint32_t seed = 8) {
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(test::triangle_slivers(50000, 5.0f, 1.0f, 4.0f, 0.01f, 0.04f, seed));
    return {"static_slivers", "static: 50k long thin triangles (length 1-4, width 0.01-0.04), random directions, cube of side 10", scene};
}

/// About 230k triangles: the static soup, a 33-step rotor (100k triangles, two turns) and 20 crowd walkers (2-6 steps).
inline BenchScene mixed230k_scene(uint32_t seed = 6) {
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(test::triangle_soup(100000, 5.0f, 0.25f, seed));
    CurvedMotion rotor;
    rotor.center = Vec3f(0.0f, 8.0f, 0.0f);
    rotor.spin_axis = normalize(Vec3f(0.1f, 1.0f, 0.05f));
    rotor.spin_turns = 2.0f;
    // A flat blade-like ellipsoid: 2 * 250 * 200 = 100,000 triangles.
    scene->geometries.push_back(moving_mesh(make_blob(1.0f, 250, 201, Vec3f(4.0f, 0.3f, 1.0f), 0.05f, 9), rotor, 33));
    const MeshData body = make_blob(0.5f, 32, 25, Vec3f(0.8f, 1.8f, 0.6f), 0.12f, 77);  // 1,536 triangles
    for (int w = 0; w < 20; ++w) {
        CurvedMotion m;
        const float pivot = test::uniform(rng, 3.0f, 10.0f), angle = test::uniform(rng, 0.15f, 0.6f);
        m.center = Vec3f(float(w % 5) * 2.5f - 5.0f, -6.0f, float(w / 5) * 2.5f - 4.0f);
        m.spin_axis = Vec3f(0, 1, 0);
        m.spin_turns = angle / 6.2831853f * (w % 2 ? 1.0f : -1.0f);
        m.orbit_e1 = Vec3f(1, 0, 0);
        m.orbit_e2 = Vec3f(0, 0, w % 2 ? -1.0f : 1.0f);
        m.orbit_radius = pivot;
        m.orbit_turns = angle / 6.2831853f;
        m.wave_dir = Vec3f(0, 1, 0);
        m.wave_amp = 0.06f;
        m.wave_freq = 4.0f;
        m.wave_turns = 1.0f + float(w % 3);
        scene->geometries.push_back(moving_mesh(body, m, 2 + uint32_t(w % 5)));
    }
    return {"mixed230k", "static soup 100k + 33-step rotor 100k tris (2 turns) + 20 walkers x 1.5k tris (2-6 steps)", scene};
}

/// A closed 20k-triangle sphere spinning `turns` times about a tilted axis through its centre, 17 steps.
inline BenchScene spinning_sphere_scene(float turns, RayOrigin origin) {
    auto scene = std::make_shared<Scene>();
    CurvedMotion m;
    m.spin_axis = normalize(Vec3f(0.2f, 1.0f, 0.1f));
    m.spin_turns = turns;
    scene->geometries.push_back(moving_mesh(make_blob(2.0f, 100, 101, Vec3f(1.0f), 0.0f, 1), m, 17));  // 20,000 tris
    char name[64];
    std::snprintf(name, sizeof name, "sphere%gturn_%s", double(turns), origin == RayOrigin::Centre ? "centre" : "outside");
    return {name, std::string("closed 20k-tri sphere spinning ") + std::to_string(int(turns)) + " turn(s), 17 steps, rays from " +
                      (origin == RayOrigin::Centre ? "its centre" : "outside"),
            scene, origin};
}

/// The paper's section 3.2 case: 10,000 small triangles uniformly on a circle, rotating about it twice (33 steps).
inline BenchScene circle_scene(uint32_t seed = 7) {
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    const uint32_t n = 10000, steps = 33;
    MotionGeometry g;
    g.type = GeometryType::Triangles;
    g.steps = steps;
    g.num_vertices = 3 * n;
    g.num_prims = n;
    g.indices.resize(3 * n);
    g.positions.resize(size_t(steps) * g.num_vertices);
    std::vector<Vec3f> local(3 * n);
    for (uint32_t i = 0; i < n; ++i) {
        const float a = 6.2831853f * float(i) / float(n);
        const Vec3f c(5.0f * std::cos(a), test::uniform(rng, -0.1f, 0.1f), 5.0f * std::sin(a));
        for (uint32_t k = 0; k < 3; ++k) local[3 * i + k] = c + test::random_unit(rng) * 0.05f, g.indices[3 * i + k] = 3 * i + k;
    }
    for (uint32_t k = 0; k < steps; ++k)
        for (uint32_t v = 0; v < g.num_vertices; ++v)
            g.positions[size_t(k) * g.num_vertices + v] = test::rotate(local[v], Vec3f(0, 1, 0), 2.0f * 6.2831853f * float(k) / float(steps - 1));
    g.finalize();
    scene->geometries.push_back(std::move(g));
    return {"circle", "paper 3.2: 10k small triangles on a circle rotating about it twice, 33 steps, rays from outside", scene,
            RayOrigin::Outside};
}

/// Rays from outside the scene (`Outside`), from its centre (`Centre`) or from random points of its bounds
/// (`Interior`), uniform random times.
inline std::vector<Ray> make_volume_rays(const Scene& scene, RayOrigin origin, uint32_t seed, size_t n) {
    std::mt19937 rng(seed);
    const BBox3f b = test::scene_bounds(scene);
    const Vec3f c = b.center();
    const float radius = 0.5f * length(b.size());
    std::vector<Ray> rays(n);
    for (Ray& r : rays) {
        r.time = test::uniform(rng, 0.0f, 1.0f);
        if (origin == RayOrigin::Centre) {
            r.org = c;
            r.dir = test::random_unit(rng);
        } else if (origin == RayOrigin::Interior) {
            r.org = Vec3f(test::uniform(rng, b.lower.x, b.upper.x), test::uniform(rng, b.lower.y, b.upper.y),
                          test::uniform(rng, b.lower.z, b.upper.z));
            r.dir = test::random_unit(rng);
        } else {
            r.org = c + test::random_unit(rng) * (3.0f * radius);
            const Vec3f target(test::uniform(rng, b.lower.x, b.upper.x), test::uniform(rng, b.lower.y, b.upper.y),
                               test::uniform(rng, b.lower.z, b.upper.z));
            r.dir = normalize(target - r.org);
        }
        r.tnear = 0.0f;
    }
    return rays;
}

/// Camera rays: a pinhole camera at two scene radii from the centre looking at it (40 degree field of view),
/// `n` rays on a square grid in scanline order (coherent), random time per ray.
inline std::vector<Ray> make_camera_rays(const Scene& scene, uint32_t seed, size_t n) {
    std::mt19937 rng(seed);
    const BBox3f b = test::scene_bounds(scene);
    const Vec3f c = b.center();
    const float radius = 0.5f * length(b.size());
    const Vec3f eye = c + normalize(Vec3f(0.4f, 0.5f, 1.0f)) * (2.0f * radius);
    const Vec3f fwd = normalize(c - eye), right = normalize(cross(fwd, Vec3f(0, 1, 0))), up = cross(right, fwd);
    const size_t side = std::max<size_t>(1, size_t(std::sqrt(double(n))));
    const float h = std::tan(20.0f * 3.14159265f / 180.0f);
    std::vector<Ray> rays;
    rays.reserve(side * side);
    for (size_t y = 0; y < side; ++y)
        for (size_t x = 0; x < side; ++x) {
            Ray r;
            const float sx = (2.0f * (float(x) + 0.5f) / float(side) - 1.0f) * h, sy = (1.0f - 2.0f * (float(y) + 0.5f) / float(side)) * h;
            r.org = eye;
            r.dir = normalize(fwd + right * sx + up * sy);
            r.time = test::uniform(rng, 0.0f, 1.0f);
            r.tnear = 0.0f;
            rays.push_back(r);
        }
    return rays;
}

/// `n` incoherent rays: origin at a random point of a random primitive (uniform over primitives) at a uniform
/// random time (re-drawn until the primitive is alive), uniformly random direction, tnear a small offset.
inline std::vector<Ray> make_surface_rays(const Scene& scene, uint32_t seed, size_t n) {
    std::mt19937 rng(seed);
    std::vector<size_t> prefix;  // prefix[g] = primitives before geometry g
    size_t total = 0;
    for (const auto& g : scene.geometries) { prefix.push_back(total); total += g.num_prims; }
    std::vector<Ray> rays;
    if (total == 0) return rays;
    const BBox3f b = test::scene_bounds(scene);
    const float eps = 1e-4f * length(b.size());
    rays.reserve(n);
    std::uniform_int_distribution<size_t> pick(0, total - 1);
    while (rays.size() < n) {
        const size_t i = pick(rng);
        const uint32_t gid = uint32_t(std::upper_bound(prefix.begin(), prefix.end(), i) - prefix.begin() - 1);
        const MotionGeometry& g = scene.geometries[gid];
        Ray r;
        r.time = test::uniform(rng, 0.0f, 1.0f);
        if (!g.alive(r.time)) continue;
        r.org = test::random_point_on_prim(rng, g, uint32_t(i - prefix[gid]), r.time);
        r.dir = test::random_unit(rng);
        r.tnear = eps;
        rays.push_back(r);
    }
    return rays;
}

}  // namespace stbvh::bench

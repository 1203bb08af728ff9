#pragma once
/// \file Scenes like those of the paper's Tables 1-3 (Woop, Afra, Benthin, HPG 2017), built from a real
/// morph-animated glTF model (../shared/scenes/Horse.glb, 984 triangles, refined for the single-character
/// scenes) and the synthetic helpers of bench_scenes.h:
///
/// | scene            | like the paper's            | steps (primitives)                                   |
/// |------------------|-----------------------------|------------------------------------------------------|
/// | paper_character  | Turtle Barbarian            | 17 (63k, galloping, 1 turn on an arc), 15 (3.9k rider) |
/// | paper_translate  | Turtle Barbarian Translate  | 6 (63k, rest pose, straight line, no deformation)    |
/// | paper_rotate05   | Turtle Barbarian Rotate 0.5x| 9 (63k, galloping, half a turn)                      |
/// | paper_rotate2    | Turtle Barbarian Rotate 2x  | 33 (63k, galloping, two turns)                       |
/// | paper_crowd      | Turtle Barbarian Crowd      | 2-6 (300 copies), 15 (10 copies), 33 (hero, 15.7k)   |
/// | paper_train      | Train                       | 9 (cars and wheels on a curved track), 3 (trees)     |
///
/// Like the paper's measurements, the scenes hold moving geometry only (no static ground).

#include <array>
#include <functional>
#include <map>
#include <utility>

#include "bench_scenes.h"

namespace stbvh::bench::paper {

/// A refined triangle mesh whose vertices are fixed affine combinations of an original mesh's vertices
/// (midpoint subdivision: every level splits each triangle into four), so any pose of the original mesh
/// gives the refined pose.
struct Refinement {
    std::vector<std::array<std::pair<uint32_t, float>, 3>> weights;  ///< per refined vertex: 3 (vertex, weight)
    std::vector<uint32_t> indices;                                    ///< 3 per refined triangle

    /// The refined positions of the original positions `p`.
    std::vector<Vec3f> apply(const std::vector<Vec3f>& p) const {
        std::vector<Vec3f> out(weights.size());
        for (size_t v = 0; v < weights.size(); ++v) {
            const auto& w = weights[v];
            out[v] = p[w[0].first] * w[0].second + p[w[1].first] * w[1].second + p[w[2].first] * w[2].second;
        }
        return out;
    }
};

/// `levels` of midpoint subdivision of the triangles `indices` over `num_vertices` vertices (4^levels times
/// the triangles; shared edges share their midpoints).
inline Refinement refine(const std::vector<uint32_t>& indices, size_t num_vertices, int levels) {
    Refinement r;
    for (uint32_t v = 0; v < num_vertices; ++v) r.weights.push_back({{{v, 1.0f}, {v, 0.0f}, {v, 0.0f}}});
    r.indices = indices;
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
        auto midpoint = [&](uint32_t a, uint32_t b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            // Both ends lie in one original triangle: their combinations use at most three vertices.
            std::map<uint32_t, float> sum;
            for (const auto& e : r.weights[a]) sum[e.first] += 0.5f * e.second;
            for (const auto& e : r.weights[b]) sum[e.first] += 0.5f * e.second;
            std::vector<std::pair<uint32_t, float>> terms(sum.begin(), sum.end());
            std::sort(terms.begin(), terms.end(), [](const auto& x, const auto& y) { return x.second > y.second; });
            std::array<std::pair<uint32_t, float>, 3> w{{terms[0], terms[0], terms[0]}};
            w[1].second = w[2].second = 0.0f;
            for (size_t i = 1; i < std::min<size_t>(3, terms.size()); ++i) w[i] = terms[i];
            const uint32_t id = uint32_t(r.weights.size());
            r.weights.push_back(w);
            mid.emplace(key, id);
            return id;
        };
        std::vector<uint32_t> next;
        for (size_t t = 0; t + 2 < r.indices.size(); t += 3) {
            const uint32_t a = r.indices[t], b = r.indices[t + 1], c = r.indices[t + 2];
            const uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
            next.insert(next.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
        }
        r.indices = std::move(next);
    }
    return r;
}

/// A morph-animated model, scaled to about 2 units long with its feet at y = 0 and centred on the y axis,
/// refined `levels` times.
class Character {
   public:
    Character(const gltf::MorphMesh& model, int levels) : model_(model), refined_(refine(model.indices, model.base.size(), levels)) {
        BBox3f rest;
        for (const Vec3f& p : model.base) rest.extend(p);
        scale_ = 2.0f / std::max(1e-6f, reduce_max(rest.size()));
        offset_ = Vec3f(-rest.center().x, -rest.lower.y, -rest.center().z);
    }
    /// Triangles of the refined mesh.
    size_t triangles() const { return refined_.indices.size() / 3; }
    /// The refined pose at `cycle` in [0, 1] of the model's animation (a negative cycle: the rest pose), times `size`.
    std::vector<Vec3f> pose(float cycle, float size) const {
        std::vector<Vec3f> p = cycle < 0.0f ? model_.base : model_.positions_at(model_.duration() * std::fmod(cycle, 1.0f));
        for (Vec3f& v : p) v = (v + offset_) * (scale_ * size);
        return refined_.apply(p);
    }
    /// A geometry with `steps` equidistant steps over [0, 1]: at step time u, the pose at cycle `cycle(u)`
    /// moved by `place(point, u)`.
    MotionGeometry geometry(uint32_t steps, float size, const std::function<float(float)>& cycle,
                            const std::function<Vec3f(Vec3f, float)>& place) const {
        MotionGeometry g;
        g.type = GeometryType::Triangles;
        g.steps = steps;
        g.num_vertices = uint32_t(refined_.weights.size());
        g.num_prims = uint32_t(triangles());
        g.indices = refined_.indices;
        g.positions.resize(size_t(steps) * g.num_vertices);
        for (uint32_t k = 0; k < steps; ++k) {
            const float u = steps > 1 ? float(k) / float(steps - 1) : 0.0f;
            const std::vector<Vec3f> p = pose(cycle(u), size);
            for (uint32_t v = 0; v < g.num_vertices; ++v) g.positions[size_t(k) * g.num_vertices + v] = place(p[v], u);
        }
        g.finalize();
        return g;
    }

   private:
    gltf::MorphMesh model_;
    Refinement refined_;
    float scale_ = 1.0f;
    Vec3f offset_;
};

constexpr float kTwoPi = 6.2831853f;

/// Rotation by `turns` about the vertical axis through the origin, then a shift.
inline Vec3f turn_about_y(Vec3f p, float turns, Vec3f shift = Vec3f(0.0f)) {
    return test::rotate(p, Vec3f(0, 1, 0), kTwoPi * turns) + shift;
}

/// The galloping character spinning `turns` about its vertical axis while running along a quarter circle
/// of radius 3, with `steps` steps (a whole gallop cycle); for 1 turn (17 steps) also a rider (a copy
/// refined once, half the size, on its back) with 15 steps.
inline BenchScene character_scene(const std::string& path, const char* name, float turns, uint32_t steps) {
    const gltf::MorphMesh model = gltf::load_glb_morph_mesh(path);
    const Character body(model, 3), rider(model, 1);
    auto scene = std::make_shared<Scene>();
    auto place = [turns](float lift) {
        return [turns, lift](Vec3f p, float u) {
            const Vec3f along = turn_about_y(Vec3f(3.0f, 0.0f, 0.0f), 0.25f * u) - Vec3f(3.0f, 0.0f, 0.0f);
            return turn_about_y(p + Vec3f(0.0f, lift, 0.0f), turns * u, along);
        };
    };
    scene->geometries.push_back(body.geometry(steps, 1.0f, [](float u) { return u; }, place(0.0f)));
    if (turns == 1.0f) scene->geometries.push_back(rider.geometry(15, 0.5f, [](float u) { return 0.3f + u; }, place(1.2f)));
    return {name, std::to_string(body.triangles()) + "-tri galloping " + path.substr(path.find_last_of('/') + 1) +
                      " spinning " + (turns == 0.5f ? "0.5" : std::to_string(int(turns))) + " turn(s) on an arc, " +
                      std::to_string(steps) + " steps" + (turns == 1.0f ? "; a 15-step rider" : ""),
            scene};
}

/// The character in its rest pose (no deformation) moving along a straight line, 6 steps.
inline BenchScene translate_scene(const std::string& path) {
    const Character body(gltf::load_glb_morph_mesh(path), 3);
    auto scene = std::make_shared<Scene>();
    scene->geometries.push_back(body.geometry(6, 1.0f, [](float) { return -1.0f; },
                                              [](Vec3f p, float u) { return p + Vec3f(1.5f, 0.2f, -0.8f) * u; }));
    return {"paper_translate", std::to_string(body.triangles()) + "-tri rest pose, straight-line translation (no deformation), 6 steps",
            scene};
}

/// 300 galloping copies with 2 to 6 steps and 10 with 15 steps, on arcs, and a 33-step hero (refined twice,
/// 4x the size) galloping a whole cycle while turning half a turn.
inline BenchScene crowd_scene(const std::string& path, uint32_t seed = 11) {
    const gltf::MorphMesh model = gltf::load_glb_morph_mesh(path);
    const Character copy(model, 0), hero(model, 2);
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    for (int h = 0; h < 310; ++h) {
        const Vec3f start(float(h % 20) * 2.4f - 23.0f + test::uniform(rng, -0.3f, 0.3f), 0.0f,
                          float(h / 20) * 2.4f - 18.0f + test::uniform(rng, -0.3f, 0.3f));
        const float pivot = test::uniform(rng, 4.0f, 12.0f), arc = test::uniform(rng, 0.1f, 0.4f) / kTwoPi * (h % 2 ? 1.0f : -1.0f);
        const float phase = test::uniform(rng, 0.0f, 1.0f);
        const uint32_t steps = h < 300 ? 2 + uint32_t(h % 5) : 15;
        const float cycle = h < 300 ? 0.25f : 1.0f;  // the 15-step ones gallop a whole cycle
        scene->geometries.push_back(copy.geometry(
            steps, 1.0f, [phase, cycle](float u) { return phase + cycle * u; },
            [start, pivot, arc](Vec3f p, float u) {
                const Vec3f c(pivot, 0.0f, 0.0f);  // walk on a circle about a pivot beside the start
                return turn_about_y(p - c, arc * u, start + c);
            }));
    }
    scene->geometries.push_back(hero.geometry(33, 4.0f, [](float u) { return u; }, [](Vec3f p, float u) {
        return turn_about_y(p, 0.5f * u, Vec3f(0.0f, 0.0f, 24.0f));
    }));
    return {"paper_crowd", "300 galloping copies (984 tris) with 2-6 steps, 10 with 15 steps, on arcs; a " +
                               std::to_string(hero.triangles()) + "-tri hero with 33 steps",
            scene};
}

/// A train on a curved track: 6 cars (14.4k tris each) and 48 spinning wheels (576 tris each) going
/// 1/60 of a circle of radius 30 (wheels 0.9 turns), 9 steps; 10 trees (1k tris each) swaying beside the track, 3 steps.
inline BenchScene train_scene(uint32_t seed = 12) {
    std::mt19937 rng(seed);
    auto scene = std::make_shared<Scene>();
    const float R = 30.0f, sweep = 1.0f / 60.0f;
    const MeshData car = make_blob(1.0f, 120, 61, Vec3f(1.2f, 1.0f, 4.0f), 0.04f, 21);  // 14,400 tris
    const MeshData wheel = make_torus(0.45f, 0.12f, 24, 12);                           // 576 tris
    // A point of the train at `track` (car-local, z along the track) placed on the circle at time u.
    auto on_track = [R, sweep](Vec3f local, float car_angle, float u) {
        const Vec3f p = local + Vec3f(R, 0.0f, 0.0f);
        return test::rotate(p, Vec3f(0, 1, 0), car_angle + kTwoPi * sweep * u);
    };
    for (int c = 0; c < 6; ++c) {
        const float car_angle = -float(c) * 9.0f / R;  // cars 9 units apart along the track
        MotionGeometry g = moving_mesh(car, CurvedMotion{}, 9);
        for (uint32_t k = 0; k < 9; ++k)
            for (uint32_t v = 0; v < g.num_vertices; ++v)
                g.positions[size_t(k) * g.num_vertices + v] = on_track(car.points[v] + Vec3f(0.0f, 1.6f, 0.0f), car_angle, float(k) / 8.0f);
        g.finalize();
        scene->geometries.push_back(std::move(g));
        for (int w = 0; w < 8; ++w) {
            const Vec3f hub((w % 2 ? 1.0f : -1.0f) * 1.25f, 0.45f, float(w / 2) * 2.2f - 3.3f);
            MotionGeometry wg = moving_mesh(wheel, CurvedMotion{}, 9);
            for (uint32_t k = 0; k < 9; ++k) {
                const float u = float(k) / 8.0f, spin = kTwoPi * sweep * R / 0.57f * u;  // rolling without slip
                for (uint32_t v = 0; v < wg.num_vertices; ++v) {
                    // The torus lies in the xz plane: stand it up (axle along x) and roll it about the axle.
                    const Vec3f upright = test::rotate(wheel.points[v], Vec3f(0, 0, 1), 0.5f * 3.14159265f);
                    const Vec3f rolled = test::rotate(upright, Vec3f(1, 0, 0), spin);
                    wg.positions[size_t(k) * wg.num_vertices + v] = on_track(rolled + hub, car_angle, u);
                }
            }
            wg.finalize();
            scene->geometries.push_back(std::move(wg));
        }
    }
    const MeshData tree = make_blob(1.0f, 32, 17, Vec3f(0.8f, 2.0f, 0.8f), 0.15f, 22);  // 1,024 tris
    for (int t = 0; t < 10; ++t) {
        CurvedMotion sway;
        const float a = test::uniform(rng, 0.0f, kTwoPi * sweep);
        sway.center = test::rotate(Vec3f(R + (t % 2 ? 6.0f : -6.0f), 2.0f, 0.0f), Vec3f(0, 1, 0), a);
        sway.wave_dir = Vec3f(0, 1, 0);
        sway.wave_amp = 0.15f;
        sway.wave_freq = 1.5f;
        sway.wave_turns = 0.5f;
        scene->geometries.push_back(moving_mesh(tree, sway, 3));
    }
    return {"paper_train", "6 cars x 14.4k tris + 48 rolling wheels x 576 tris on a curved track (9 steps), 10 swaying trees x 1k tris (3 steps)",
            scene};
}

/// The paper's figures for one of its scenes: Table 2 (BVH = Embree's per-segment BVHs, STBVH) and
/// Table 3 (peak build memory), on an Intel Xeon E5-2699 v4 (Broadwell, 22 cores, 2.2 GHz), 32 GB,
/// Intel C++ 17.0.2, Linux.
struct PaperRow {
    const char* scene;      ///< the paper's scene name
    double mb[2], sah[2], build_mprims[2], render_mrays[2], peak_mb[2];  ///< {BVH, STBVH}
};

/// Table 2 and Table 3 of the paper, the rows matching our scenes.
inline const PaperRow* paper_row(const std::string& our_scene) {
    static const std::pair<const char*, PaperRow> rows[] = {
        {"paper_character", {"Turtle Barbarian", {68.7, 68}, {8.5, 9.1}, {2.17, 1.45}, {62.0, 57.2}, {86.9, 143.6}}},
        {"paper_translate", {"Turtle Barbarian Translate", {24.8, 13.3}, {11, 11.7}, {6.13, 5.32}, {79.0, 79.6}, {32.7, 24.5}}},
        {"paper_rotate05", {"Turtle Barbarian Rotate 0.5x", {39.1, 39.6}, {8.6, 6.9}, {4.05, 2.6}, {121.6, 115.2}, {46.3, 91.2}}},
        {"paper_rotate2", {"Turtle Barbarian Rotate 2x", {156.4, 158.4}, {5.9, 7}, {0.99, 0.73}, {117.4, 106.4}, {187.5, 321.3}}},
        {"paper_crowd", {"Turtle Barbarian Crowd", {6898.9, 786.1}, {11, 11.1}, {2.75, 11.45}, {40.1, 49.5}, {7525.9, 1559.2}}},
        {"paper_train", {"Train", {1788.4, 1529.7}, {2, 2.1}, {2.83, 1.73}, {43.3, 41.4}, {1953.4, 2358.5}}},
    };
    for (const auto& r : rows)
        if (our_scene == r.first) return &r.second;
    return nullptr;
}

}  // namespace stbvh::bench::paper

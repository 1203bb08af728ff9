// Two-level STBVH: transform motion (Cycles' decomposition), conservative bounds of rotating instances under
// dense sampling, and instance traversal against brute force over the flattened (world-space baked) instances.

#include <gtest/gtest.h>

#include <random>

#include "random_scene.h"
#include "stbvh/builder/add_instance.h"
#include "stbvh/builder/build_accel.h"
#include "stbvh/motion/instance_bounds.h"
#include "tree_walk.h"

namespace stbvh {
namespace {

using test::uniform;

/// Instance-to-world: rotation by `angle` about unit `axis`, then per-axis scale first, then translation.
AffineTransform trs(Vec3f axis, float angle, Vec3f scale, Vec3f translate) {
    AffineTransform a;
    for (int c = 0; c < 3; ++c) {
        Vec3f e(0.0f);
        e[c] = scale[c];
        const Vec3f col = test::rotate(e, axis, angle);
        for (int r = 0; r < 3; ++r) a.m[r][c] = col[r];
    }
    for (int r = 0; r < 3; ++r) a.m[r][3] = translate[r];
    return a;
}

TEST(TransformMotion, DecomposeComposeRoundTrip) {
    std::mt19937 rng(5);
    for (int k = 0; k < 200; ++k) {
        AffineTransform a = trs(test::random_unit(rng), uniform(rng, -6, 6),
                                {uniform(rng, 0.2f, 3), uniform(rng, 0.2f, 3), uniform(rng, 0.2f, 3)},
                                {uniform(rng, -5, 5), uniform(rng, -5, 5), uniform(rng, -5, 5)});
        if (k % 3 == 0) a.m[0][1] += 0.4f;  // shear
        if (k % 5 == 0)
            for (int r = 0; r < 3; ++r) a.m[r][0] = -a.m[r][0];  // mirrored
        DecomposedTransform d;
        ASSERT_TRUE(decompose(a, d));
        const AffineTransform b = compose(d);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) EXPECT_NEAR(a.m[r][c], b.m[r][c], 2e-5f * 8) << k;
    }
    AffineTransform singular;
    singular.m[1][1] = 0.0f;
    DecomposedTransform d;
    EXPECT_FALSE(decompose(singular, d));
}

TEST(TransformMotion, RotationFollowsTheArcNotTheChord) {
    // 170 degrees about z between two samples: halfway is 85 degrees, at full radius (a chord would shrink it).
    std::vector<DecomposedTransform> d;
    ASSERT_EQ(decompose_motion({trs({0, 0, 1}, 0.0f, Vec3f(1), Vec3f(0)), trs({0, 0, 1}, 2.967f, Vec3f(1), Vec3f(0))}, d), -1);
    for (float f : {0.25f, 0.5f, 0.75f}) {
        const Vec3f p = compose(interpolate(d[0], d[1], f)).point({2, 0, 0});
        EXPECT_NEAR(length(p), 2.0f, 1e-5f);
        EXPECT_NEAR(std::atan2(p.y, p.x), 2.967f * f, 1e-5f);
    }
    // Consecutive samples on opposite quaternion hemispheres are flipped onto the shorter arc.
    ASSERT_EQ(decompose_motion({trs({0, 0, 1}, 3.0f, Vec3f(1), Vec3f(0)), trs({0, 0, 1}, 3.5f, Vec3f(1), Vec3f(0))}, d), -1);
    EXPECT_GT(dot(d[0].rotation, d[1].rotation), 0.0f);
    const Vec3f mid = compose(interpolate(d[0], d[1], 0.5f)).point({1, 0, 0});
    EXPECT_NEAR(std::atan2(mid.y, mid.x), 3.25f - 2.0f * float(M_PI), 1e-5f);
}

/// A prototype: a small triangle soup off the pivot (so rotation sweeps big arcs), with `steps` deformation steps.
std::shared_ptr<Scene> make_prototype(std::mt19937& rng, uint32_t steps, int tris, Vec3f offset) {
    auto s = std::make_shared<Scene>();
    MotionGeometry g;
    g.steps = steps;
    g.num_vertices = uint32_t(3 * tris);
    g.num_prims = uint32_t(tris);
    g.positions.resize(size_t(steps) * g.num_vertices);
    for (uint32_t v = 0; v < g.num_vertices; ++v) {
        const Vec3f p = offset + Vec3f(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
        for (uint32_t k = 0; k < steps; ++k) g.positions[size_t(k) * g.num_vertices + v] = p + Vec3f(0.3f * float(k), 0, 0);
    }
    for (uint32_t i = 0; i < g.num_vertices; ++i) g.indices.push_back(i);
    g.finalize();
    s->geometries.push_back(std::move(g));
    return s;
}

std::shared_ptr<const Accel> build(std::shared_ptr<const Scene> s, BuildMethod m = BuildMethod::Stbvh, int width = 8) {
    BuildConfig c;
    c.method = m;
    c.width = width;
    return build_accel(std::move(s), c);
}

/// Random rotating samples: up to `max_angle` per segment about a random axis, with scale and translation changes.
std::vector<AffineTransform> spinning(std::mt19937& rng, int M, float max_angle) {
    const Vec3f axis = test::random_unit(rng);
    std::vector<AffineTransform> xs;
    float angle = uniform(rng, 0, 6);
    for (int k = 0; k < M; ++k) {
        xs.push_back(trs(axis, angle, {uniform(rng, 0.5f, 2), uniform(rng, 0.5f, 2), uniform(rng, 0.5f, 2)},
                         {uniform(rng, -4, 4), uniform(rng, -4, 4), uniform(rng, -4, 4)}));
        angle += uniform(rng, 0.6f, 1.0f) * max_angle;
    }
    return xs;
}

TEST(InstanceBounds, ConservativeAtEveryTimeUnderDenseSampling) {
    std::mt19937 rng(11);
    auto proto_scene = make_prototype(rng, 1, 12, {3, 0, 0});
    auto proto = build(proto_scene);
    int checked = 0;
    for (int trial = 0; trial < 24; ++trial) {
        Scene top;
        const int M = 2 + trial % 5;
        // Up to 179 degrees per segment (slerp takes the short arc, so this is the most a segment can turn);
        // over several segments the instance turns well past a full turn.
        const float max_angle = trial % 2 ? 3.124f : 1.5f;
        const TimeRange life = trial % 3 ? TimeRange(0, 1) : TimeRange(0.2f, 0.7f);
        const uint32_t id = add_instance(top, proto, spinning(rng, M, max_angle), life);
        const MotionGeometry& g = top.geometries[id];
        const Instance& inst = top.instances[g.instance_id];
        for (int r = 0; r < 20; ++r) {
            float a = uniform(rng, 0, 1), b = uniform(rng, 0, 1);
            if (r == 0) a = 0, b = 1;
            if (a > b) std::swap(a, b);
            if (!(b > a)) continue;
            const LBBox3f lb = instance_linear_bounds(g, inst, {a, b});
            for (int k = 0; k <= 2000; ++k) {
                const float t = a + (b - a) * float(k) / 2000.0f;
                const float s = g.local_time(t), i = std::min(std::floor(s), float(g.segments() - 1));
                const AffineTransform x = inst.transform_at({uint32_t(i), s - i});
                const BBox3f box = lb.interpolate((t - a) / (b - a));
                for (const Vec3f& p : proto_scene->geometries[0].positions) {
                    const Vec3f w = x.point(p);
                    ASSERT_TRUE(box.contains(w)) << "trial " << trial << " range [" << a << ", " << b << "] t " << t;
                    ++checked;
                }
            }
        }
    }
    EXPECT_GT(checked, 1000000);
}

TEST(InstanceBounds, NotMuchLooserThanTheSweptBox) {
    // A half turn between two samples: the linear bounds must not be far bigger than the box swept by the arc.
    std::mt19937 rng(3);
    auto proto = build(make_prototype(rng, 1, 4, {3, 0, 0}));
    Scene top;
    const uint32_t id = add_instance(top, proto, {trs({0, 0, 1}, 0, Vec3f(1), Vec3f(0)), trs({0, 0, 1}, 3.1f, Vec3f(1), Vec3f(0))}, {0, 1});
    const LBBox3f lb = instance_linear_bounds(top.geometries[id], top.instances[0], {0, 1});
    const float r = corner_radius(proto->bounds());
    EXPECT_LT(lb.bounds0.size().x, 2.3f * r);
    EXPECT_LT(lb.bounds0.size().y, 2.3f * r);
}

/// World-space baking of a top-level scene at one time: every alive triangle geometry at time t as a static mesh,
/// every alive instance's prototype geometries interpolated to t and transformed. `origin[g]` = (inst_id, geom_id).
std::shared_ptr<Scene> flatten(const Scene& top, float t, std::vector<std::pair<uint32_t, uint32_t>>& origin) {
    auto out = std::make_shared<Scene>();
    auto bake = [&](const MotionGeometry& g, const AffineTransform* x, uint32_t inst, uint32_t gid) {
        if (!g.alive(t)) return;
        MotionGeometry s;
        s.num_vertices = g.num_vertices;
        s.num_prims = g.num_prims;
        s.indices = g.indices;
        s.positions.resize(g.num_vertices);
        const SegmentLookup seg = g.segment_at(t);
        for (uint32_t v = 0; v < g.num_vertices; ++v) s.positions[v] = x ? x->point(g.position_at(seg, v)) : g.position_at(seg, v);
        s.finalize();
        out->geometries.push_back(std::move(s));
        origin.push_back({inst, gid});
    };
    for (uint32_t gi = 0; gi < top.geometries.size(); ++gi) {
        const MotionGeometry& g = top.geometries[gi];
        if (g.type != GeometryType::Instance) { bake(g, nullptr, kInvalidId, gi); continue; }
        if (!g.alive(t)) continue;
        const Instance& inst = top.instances[g.instance_id];
        const AffineTransform x = inst.transform_at(g.segment_at(t));
        const Scene& ps = inst.prototype->scene();
        for (uint32_t pg = 0; pg < ps.geometries.size(); ++pg) bake(ps.geometries[pg], &x, gi, pg);
    }
    return out;
}

// The per-segment arcs that add_instance keeps give the same bits as interpolating the quaternions afresh.
TEST(InstanceTransforms, ArcsGiveTheFreshBits) {
    std::mt19937 rng(7);
    auto proto = build(make_prototype(rng, 1, 4, {1, 0, 0}));
    Scene top;
    const int Ms[] = {2, 3, 7, 9};
    for (int i = 0; i < 100; ++i) add_instance(top, proto, spinning(rng, Ms[i % 4], i % 2 ? 3.0f : 0.3f), {0, 1});
    std::vector<float> times;
    for (int k = 0; k < 7; ++k) times.push_back(uniform(rng, 0.0f, 1.0f));
    times.push_back(0.0f), times.push_back(1.0f);
    for (const Instance& inst : top.instances) EXPECT_EQ(inst.arcs.size(), inst.samples.size() - 1);
    for (int round = 0; round < 4000; ++round) {
        const uint32_t g = uint32_t(rng() % top.geometries.size());
        const float t = times[rng() % times.size()];
        const MotionGeometry& geom = top.geometries[g];
        const Instance& inst = top.instances[geom.instance_id];
        const SegmentLookup seg = geom.segment_at(t);
        const DecomposedTransform &a = inst.samples[seg.index], &b = inst.samples[seg.index + 1];
        const AffineTransform fresh = compose(interpolate(a, b, seg.fraction));  // arcs computed here
        const AffineTransform fresh_inv = fresh.inverse();
        const InstanceTransforms m = instance_transforms_at(inst, geom, t);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) {
                ASSERT_EQ(m.to_world.m[r][c], fresh.m[r][c]) << "instance " << g << " t " << t;
                ASSERT_EQ(m.to_instance.m[r][c], fresh_inv.m[r][c]) << "instance " << g << " t " << t;
            }
    }
}

TEST(InstanceTraversal, MatchesBruteForceOverFlattenedInstances) {
    std::mt19937 rng(21);
    // Two prototypes (one deforming with 3 steps, one static) and a few moving top-level meshes beside the instances.
    auto p0 = build(make_prototype(rng, 3, 40, {1.5f, 0, 0}));
    auto p1 = build(make_prototype(rng, 1, 30, {0, 0, 0}), BuildMethod::Stbvh, 4);
    auto top = std::make_shared<Scene>();
    {
        auto extra = make_prototype(rng, 5, 30, {0, 4, 0});  // a plain deforming mesh at the top level
        top->geometries.push_back(extra->geometries[0]);
    }
    const int Ms[] = {1, 2, 3, 7};
    for (int i = 0; i < 24; ++i) {
        const TimeRange life = i % 4 == 3 ? TimeRange(0.25f, 0.75f) : TimeRange(0, 1);
        auto xs = spinning(rng, Ms[i % 4], i % 2 ? 3.0f : 0.8f);
        for (auto& x : xs) {
            for (int r = 0; r < 3; ++r) x.m[r][3] *= 2.0f;
            if (i % 5 == 0)
                for (int r = 0; r < 3; ++r) x.m[r][1] = -x.m[r][1];  // mirrored instance
        }
        add_instance(*top, i % 3 ? p0 : p1, xs, life);
    }
    const std::shared_ptr<const Scene> topc = top;
    auto bvh8 = build(topc), bvh4 = build(topc, BuildMethod::Stbvh, 4), brute = build(topc, BuildMethod::Brute);
    EXPECT_EQ(bvh8->stats().instances, 24u);
    EXPECT_EQ(bvh8->stats().prototypes, 2u);
    EXPECT_EQ(bvh8->stats().transform_samples, size_t(6 * (1 + 2 + 3 + 7)));

    // Rays aimed at points of the flattened scene at 12 times (0, 1, lifetime ends, segment boundaries, random).
    const float times[] = {0.0f, 1.0f, 0.25f, 0.75f, 0.5f, 1.0f / 6.0f, 0.13f, 0.37f, 0.61f, 0.88f, 0.999f, 0.04f};
    size_t hits = 0, mismatches = 0, total = 0;
    const float tol = 1e-4f;  // relative distance tolerance: the ray is transformed in float, the baked mesh is not
    for (float t : times) {
        std::vector<std::pair<uint32_t, uint32_t>> origin;
        auto flat = build(flatten(*topc, t, origin), BuildMethod::Brute);
        const Scene& fs = flat->scene();
        for (int r = 0; r < 400; ++r) {
            Ray ray;
            ray.time = t;
            ray.org = {uniform(rng, -12, 12), uniform(rng, -12, 12), uniform(rng, -12, 12)};
            if (r % 4 == 0 || fs.geometries.empty()) {
                ray.dir = test::random_unit(rng);
            } else {
                const MotionGeometry& g = fs.geometries[test::uniform_int(rng, 0, uint32_t(fs.geometries.size() - 1))];
                const uint32_t p = test::uniform_int(rng, 0, g.num_prims - 1);
                float a = uniform(rng, 0.05f, 0.9f), b = uniform(rng, 0.05f, 0.95f - a);
                const Vec3f target = g.position(0, g.vertex(p, 0)) * (1 - a - b) + g.position(0, g.vertex(p, 1)) * a +
                                     g.position(0, g.vertex(p, 2)) * b;
                ray.dir = (target - ray.org) * uniform(rng, 0.3f, 3.0f);
            }
            Hit h8, h4, hb, hf;
            const bool a8 = bvh8->intersect(ray, h8), a4 = bvh4->intersect(ray, h4), ab = brute->intersect(ray, hb);
            const bool af = flat->intersect(ray, hf);
            // BVH and brute force over the instances run the same instance code: bit-identical.
            ASSERT_EQ(a8, ab);
            ASSERT_EQ(a4, ab);
            if (ab) {
                ASSERT_EQ(h8.t, hb.t); ASSERT_EQ(h4.t, hb.t);
                ASSERT_EQ(h8.inst_id, hb.inst_id); ASSERT_EQ(h8.geom_id, hb.geom_id); ASSERT_EQ(h8.prim_id, hb.prim_id);
            }
            ASSERT_EQ(bvh8->occluded(ray), ab);
            ASSERT_EQ(bvh4->occluded(ray), ab);
            ++total;
            if (af) ++hits;
            // Against the baked world: same hit within the tolerance, or a near-tie/edge case (counted).
            bool same = ab == af;
            if (same && af) {
                same = std::fabs(hb.t - hf.t) <= tol * std::max(1.0f, hf.t) && hb.inst_id == origin[hf.geom_id].first &&
                       hb.geom_id == origin[hf.geom_id].second && hb.prim_id == hf.prim_id;
                if (same) {  // world-space normal: parallel to the baked triangle's
                    const Vec3f n0 = normalize(hb.Ng), n1 = normalize(hf.Ng);
                    same = dot(n0, n1) > 0.9999f;
                }
            }
            mismatches += !same;
        }
    }
    EXPECT_GT(hits, total / 2);
    // Edge grazes can flip in float; allow at most 0.5% of the rays (none are expected in practice).
    EXPECT_LE(mismatches, total / 200) << mismatches << " of " << total;
}

/// Instance entries in each leaf of `bvh` (the leaf's count of Instance primitives), appended to `counts`.
template <int N>
void instances_per_leaf(const Scene& scene, const Bvh<N>& bvh, NodeRef ref, std::vector<int>& counts) {
    if (ref.is_empty()) return;
    if (ref.is_leaf()) {
        int n = 0;
        for (uint64_t k = 0; k < ref.leaf_count(); ++k)
            n += scene.geometries[bvh.leaf_entry(ref, k).geom_id].type == GeometryType::Instance;
        counts.push_back(n);
        return;
    }
    for (int i = 0; i < N; ++i) instances_per_leaf(scene, bvh, bvh.inner(ref).child[i], counts);
}

template <int N>
void expect_one_instance_per_leaf() {
    // 40 instances crowded into a small cube (static and moving, overlapping: the SAH alone would keep some of them
    // together) beside a deforming mesh, which may still share a leaf with an instance.
    std::mt19937 rng(8);
    auto proto = build(make_prototype(rng, 1, 20, Vec3f(0)));
    auto top = std::make_shared<Scene>();
    top->geometries.push_back(make_prototype(rng, 3, 30, Vec3f(0))->geometries[0]);
    for (int i = 0; i < 40; ++i) {
        auto xs = spinning(rng, i % 2 ? 3 : 1, 0.5f);
        for (auto& x : xs)
            for (int r = 0; r < 3; ++r) x.m[r][3] *= 0.25f;
        add_instance(*top, proto, xs, {0, 1});
    }
    BuildConfig c;
    c.width = N;
    const Bvh<N> bvh = test::build_tree<N>(*top, c);
    std::vector<int> counts;
    instances_per_leaf(*top, bvh, bvh.root, counts);
    int total = 0;
    for (int n : counts) {
        EXPECT_LE(n, 1) << "a leaf holds " << n << " instances";
        total += n;
    }
    EXPECT_GE(total, 40);  // every instance is in some leaf (temporal splits may put one in several)
}

TEST(InstanceTree, LeavesHoldOneInstanceEach) {
    expect_one_instance_per_leaf<8>();
    expect_one_instance_per_leaf<4>();
}

TEST(InstanceApi, BadInputThrows) {
    std::mt19937 rng(1);
    auto proto = build(make_prototype(rng, 1, 4, Vec3f(0)));
    Scene s;
    AffineTransform singular;
    singular.m[2][2] = 0.0f;
    EXPECT_THROW(add_instance(s, proto, {}, {0, 1}), std::invalid_argument);
    EXPECT_THROW(add_instance(s, proto, {AffineTransform(), singular}, {0, 1}), std::invalid_argument);
    EXPECT_THROW(add_instance(s, nullptr, {AffineTransform()}, {0, 1}), std::invalid_argument);
    EXPECT_THROW(add_instance(s, proto, {AffineTransform()}, {0.5f, 0.5f}), std::invalid_argument);
    AffineTransform nan;
    nan.m[0][3] = NAN;
    EXPECT_THROW(add_instance(s, proto, {nan}, {0, 1}), std::invalid_argument);
    auto nested_scene = std::make_shared<Scene>();
    add_instance(*nested_scene, proto, {AffineTransform()}, {0, 1});
    auto nested = build(nested_scene);
    EXPECT_THROW(add_instance(s, nested, {AffineTransform()}, {0, 1}), std::invalid_argument);
    EXPECT_TRUE(s.instances.empty());
}

}  // namespace
}  // namespace stbvh

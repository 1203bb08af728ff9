"""Instances in the Python API: Scene.add_instance, inst_id in hits, stats per level, rendering, and the
same hits as the instances baked into world space (within a float tolerance: the ray is transformed, the
baked mesh is not)."""

import math

import numpy as np
import pytest

import stbvh

TOL = 1e-4  # relative hit-distance tolerance between instanced and baked geometry


def box_mesh(center=(0, 0, 0), size=1.0):
    c = np.asarray(center, np.float32)
    P = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], np.float32) * (size / 2) + c
    T = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    return P, T


def rot_z(angle, translate=(0, 0, 0), scale=1.0):
    m = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    m[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) * scale
    m[:3, 3] = translate
    return m


def prototype(deforming=False):
    P, T = box_mesh((2.0, 0, 0), 1.0)  # off the pivot, so rotation sweeps an arc
    s = stbvh.Scene()
    pos = np.stack([P, P * np.float32(1.2)]) if deforming else P[None]
    s.add_triangles(pos, T, materials=np.arange(12) % 2)
    return s.build(), pos, T


def spinning_track(k, M):
    # Rotation about z by up to 170 degrees per sample step, translation along x: slerp = angle lerp here.
    angles = [0.3 * k + j * math.radians(170 if k % 2 else 60) for j in range(M)]
    trans = [(k - 4.0, 0.5 * j, 0.1 * k) for j in range(M)]
    return angles, trans


def baked_at(t, instances, proto_pos, T):
    """World-space triangles of every alive instance at time t (rotations about z: exact angle lerp)."""
    s = stbvh.Scene()
    owners, tris = [], []
    for inst_id, (angles, trans, (t0, t1)) in instances.items():
        if not (t0 <= t < t1 or (t1 == 1.0 and t == 1.0)):
            continue
        M = len(angles)
        f = (t - t0) / (t1 - t0) * (M - 1) if M > 1 else 0.0
        i = min(int(math.floor(f)), max(M - 2, 0))
        w = f - i
        ang = angles[i] if M == 1 else (1 - w) * angles[i] + w * angles[i + 1]
        tr = np.asarray(trans[i]) if M == 1 else (1 - w) * np.asarray(trans[i]) + w * np.asarray(trans[i + 1])
        steps = proto_pos.shape[0]
        g = t * (steps - 1)
        j = min(int(math.floor(g)), max(steps - 2, 0))
        P = proto_pos[j] if steps == 1 else (1 - (g - j)) * proto_pos[j] + (g - j) * proto_pos[j + 1]
        m = rot_z(ang, tr)
        W = (P @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
        s.add_triangles(W[None], T)
        owners.append(inst_id)
        tris.append(W[T])
    return s.build(method="brute"), owners, np.concatenate(tris)


@pytest.fixture(scope="module")
def instanced():
    proto, pos, T = prototype(deforming=True)
    scene = stbvh.Scene()
    instances = {}
    for k in range(9):
        M = [1, 2, 3, 5][k % 4]
        angles, trans = spinning_track(k, M)
        rng = (0.2, 0.8) if k % 3 == 2 else (0.0, 1.0)
        xs = np.stack([rot_z(a, tr) for a, tr in zip(angles, trans)]).astype(np.float32)
        gid = scene.add_instance(proto, xs, time_range=rng)
        instances[gid] = (angles, trans, rng)
    return scene.build(), proto, pos, T, instances


def test_hits_match_baked_instances_at_the_same_times(instanced):
    accel, proto, pos, T, instances = instanced
    rng = np.random.default_rng(4)
    mismatches = total = hits = 0
    for t in [0.0, 0.1, 0.2, 0.25, 0.5, 0.61, 0.8, 0.93, 1.0]:
        flat, owners, tris = baked_at(t, instances, pos, T)
        n = 300
        org = rng.uniform(-8, 8, (n, 3)).astype(np.float32)
        org[:, 2] = 6.0
        # Aim at random points of random baked triangles (a quarter of the rays anywhere).
        b1, b2 = rng.uniform(0.05, 0.9, n), rng.uniform(0.05, 0.9, n)
        b2 = np.minimum(b2, 0.95 - b1)
        tri = tris[rng.integers(0, len(tris), n)]
        target = tri[:, 0] * (1 - b1 - b2)[:, None] + tri[:, 1] * b1[:, None] + tri[:, 2] * b2[:, None]
        target[: n // 4] = rng.uniform(-6, 6, (n // 4, 3))
        d = (target - org).astype(np.float32)
        times = np.full(n, t, np.float32)
        a = accel.intersect(org, d, times)
        b = flat.intersect(org, d, times)
        occ = accel.occluded(org, d, times)
        assert np.array_equal(occ, np.isfinite(a["t"]))
        ha, hb = np.isfinite(a["t"]), np.isfinite(b["t"])
        hits += hb.sum()
        total += n
        same = ha == hb
        both = ha & hb
        inst_b = np.array([owners[g] if g >= 0 else -1 for g in b["geom_id"]])
        same[both] &= np.abs(a["t"][both] - b["t"][both]) <= TOL * np.maximum(1.0, b["t"][both])
        same[both] &= (a["inst_id"][both] == inst_b[both]) & (a["prim_id"][both] == b["prim_id"][both])
        same[both] &= a["geom_id"][both] == 0
        na = a["Ng"][both] / np.linalg.norm(a["Ng"][both], axis=1, keepdims=True)
        nb = b["Ng"][both] / np.linalg.norm(b["Ng"][both], axis=1, keepdims=True)
        same[both] &= (na * nb).sum(axis=1) > 0.9999
        mismatches += (~same).sum()
        assert np.all(a["inst_id"][~ha] == -1)
    assert hits > total // 2
    print("mismatches", mismatches, "of", total, "hits", hits)
    assert mismatches <= total // 200, f"{mismatches} of {total}"


def test_stats_report_both_levels(instanced):
    accel, proto, *_ = instanced
    st = accel.stats
    assert st["instances"] == 9 and st["prototypes"] == 1
    assert st["transform_samples"] == sum([1, 2, 3, 5][k % 4] for k in range(9))
    assert st["prototype_bytes"] == proto.stats["bytes"] + proto.stats["geometry_bytes"]
    assert st["total_bytes"] == st["bytes"] + st["geometry_bytes"] + st["prototype_bytes"]
    assert 0 < st["instance_bytes"] <= st["geometry_bytes"]
    assert proto.stats["instances"] == 0 and proto.stats["prototypes"] == 0


def test_partial_time_range_and_static_instance():
    proto, pos, T = prototype()
    s = stbvh.Scene()
    s.add_instance(proto, rot_z(0.0, (-2.0, 0, 0)).astype(np.float32), time_range=(0.25, 0.5))  # M = 1, [4, 4]
    accel = s.build()
    org = np.array([[0.0, 0.0, 5.0]] * 4, np.float32)
    d = np.array([[0, 0, -1]] * 4, np.float32)
    h = accel.intersect(org, d, np.array([0.1, 0.25, 0.4, 0.5], np.float32))
    assert list(np.isfinite(h["t"])) == [False, True, True, False]
    assert h["t"][1] == pytest.approx(4.5, rel=1e-6)
    assert list(h["inst_id"]) == [-1, 0, 0, -1]


def test_plain_geometry_has_no_instance_id():
    P, T = box_mesh()
    s = stbvh.Scene()
    s.add_triangles(P[None], T)
    h = s.build().intersect(np.array([[0, 0, 5]], np.float32), np.array([[0, 0, -1]], np.float32), 0.5)
    assert h["inst_id"][0] == -1 and h["geom_id"][0] == 0


def test_bad_input_raises_value_error():
    proto, *_ = prototype()
    s = stbvh.Scene()
    good = np.eye(4, dtype=np.float32)
    with pytest.raises(ValueError, match="prototype must be an stbvh.Accel"):
        s.add_instance(stbvh.Scene(), good)
    with pytest.raises(ValueError, match="transforms must have shape"):
        s.add_instance(proto, np.eye(3))
    with pytest.raises(ValueError, match="need at least one sample"):
        s.add_instance(proto, np.zeros((0, 4, 4)))
    bad = np.stack([good, good])
    bad[1, 0, 3] = np.nan
    with pytest.raises(ValueError, match=r"transforms must be finite: transforms\[1\]"):
        s.add_instance(proto, bad)
    proj = good.copy()
    proj[3, 0] = 1.0
    with pytest.raises(ValueError, match=r"affine.*transforms\[0\]"):
        s.add_instance(proto, proj)
    sing = np.stack([good, good, good])
    sing[2, 1, 1] = 0.0
    with pytest.raises(ValueError, match=r"invertible: transforms\[2\]"):
        s.add_instance(proto, sing)
    with pytest.raises(ValueError, match="time_range"):
        s.add_instance(proto, good, time_range=(0.6, 0.5))
    nested = stbvh.Scene()
    nested.add_instance(proto, good)
    with pytest.raises(ValueError, match="one level of instancing"):
        s.add_instance(nested.build(), good)
    with pytest.raises(ValueError, match="normals must have shape"):
        stbvh.Scene().add_triangles(*box_mesh(), normals=np.zeros((3, 3)))
    assert s.num_geometries == 0


def test_add_instances_is_add_instance_in_one_call():
    """K instances of one prototype at once: the same geometry ids, stats and hits as K add_instance calls;
    a bad element is named by its instance and sample."""
    proto, *_ = prototype()
    xs = np.stack([np.stack([rot_z(0.2 * k + 0.5 * j, (k - 3.0, 0.3 * j, 0)) for j in range(3)])
                   for k in range(7)]).astype(np.float32)
    one, batch = stbvh.Scene(), stbvh.Scene()
    batch.add_triangles(*box_mesh((0, 0, -5)))  # ids start after what is there
    one.add_triangles(*box_mesh((0, 0, -5)))
    ids = [one.add_instance(proto, x) for x in xs]
    assert batch.add_instances(proto, xs) == ids[0] == 1 and batch.num_geometries == one.num_geometries == 8
    a, b = one.build(), batch.build()
    for key in ("instances", "transform_samples", "instance_bytes", "prototype_bytes"):
        assert a.stats[key] == b.stats[key], key
    rng = np.random.default_rng(5)
    org = np.column_stack([rng.uniform(-5, 5, 500), rng.uniform(-2, 2, 500), np.full(500, 6.0)]).astype(np.float32)
    d = np.tile(np.array([[0, 0, -1]], np.float32), (500, 1))
    t = rng.uniform(0, 1, 500).astype(np.float32)
    ha, hb = a.intersect(org, d, t), b.intersect(org, d, t)
    assert np.isfinite(ha["t"]).sum() > 50
    for key in ("t", "inst_id", "prim_id"):
        np.testing.assert_array_equal(ha[key], hb[key])
    bad = xs.copy()
    bad[4, 2, 1, 1] = np.inf
    with pytest.raises(ValueError, match=r"transforms must be finite: transforms\[4\]\[2\]"):
        stbvh.Scene().add_instances(proto, bad)
    sing = xs.copy()
    sing[5, 1, :3, :3] = 0.0
    with pytest.raises(ValueError, match=r"transforms\[5\]: transforms must be invertible: transforms\[1\]"):
        stbvh.Scene().add_instances(proto, sing)
    with pytest.raises(ValueError, match=r"shape \[K, M, 4, 4\]"):
        stbvh.Scene().add_instances(proto, xs[0])


def render_scene(instanced_scene):
    cam = np.eye(4)
    cam[:3, 3] = (0, 0, 12)
    camera = {"type": "perspective", "transforms": cam, "width": 40, "height": 30, "lens_mm": 30.0}
    mats = {"base_color": [[0.8, 0.2, 0.1], [0.1, 0.7, 0.2], [0.7, 0.7, 0.7]]}
    lights = [{"type": "world", "color": [0.3, 0.3, 0.3]}, {"type": "sun", "energy": 3.0, "direction": (0.3, 0.2, -1)}]
    return stbvh.render(instanced_scene, camera, mats, lights, {"samples": 16, "seed": 3})


def test_render_instanced_equals_baked_static_copies():
    # Static instances (M = 1) of a prototype with materials and corner normals against the same copies baked:
    # the same image up to rare float differences at edges; materials and shading normals come from the prototype.
    P, T = box_mesh((0, 0, 0), 1.5)
    normals = np.repeat((P[T] / np.linalg.norm(P[T], axis=2, keepdims=True))[None], 1, axis=0).astype(np.float32)
    mats = np.arange(12) % 2
    proto_scene = stbvh.Scene()
    proto_scene.add_triangles(P[None], T, materials=mats, normals=normals)
    proto = proto_scene.build()
    inst, baked = stbvh.Scene(), stbvh.Scene()
    baked_normals = {}
    floor = np.array([[-9, -9, -2], [9, -9, -2], [9, 9, -2], [-9, 9, -2]], np.float32)
    for s in (inst, baked):
        s.add_triangles(floor[None], np.array([[0, 1, 2], [0, 2, 3]]), materials=np.array([2, 2]))
    for k in range(6):
        m = rot_z(0.5 * k, (3.0 * (k % 3) - 3.0, 3.0 * (k // 3) - 1.5, 0.0), scale=0.8 + 0.1 * k)
        inst.add_instance(proto, m.astype(np.float32))
        W = (P @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
        gid = baked.add_triangles(W[None], T, materials=mats)
        R = m[:3, :3] / np.linalg.norm(m[:3, 0])
        baked_normals[gid] = (normals[0] @ R.T).astype(np.float32)
    a = render_scene(inst.build())
    cam = np.eye(4)
    cam[:3, 3] = (0, 0, 12)
    b = stbvh.render(baked.build(), {"type": "perspective", "transforms": cam, "width": 40, "height": 30, "lens_mm": 30.0},
                     {"base_color": [[0.8, 0.2, 0.1], [0.1, 0.7, 0.2], [0.7, 0.7, 0.7]]},
                     [{"type": "world", "color": [0.3, 0.3, 0.3]}, {"type": "sun", "energy": 3.0, "direction": (0.3, 0.2, -1)}],
                     {"samples": 16, "seed": 3}, normals=baked_normals)
    diff = np.abs(a[..., :3] - b[..., :3])
    assert np.sqrt((diff ** 2).mean()) < 0.01 * a[..., :3].mean()
    # Without the prototype's normals the smooth shading is gone: the comparison can fail.
    proto_flat = stbvh.Scene()
    proto_flat.add_triangles(P[None], T, materials=mats)
    flat = stbvh.Scene()
    flat.add_triangles(floor[None], np.array([[0, 1, 2], [0, 2, 3]]), materials=np.array([2, 2]))
    pf = proto_flat.build()
    for k in range(6):
        flat.add_instance(pf, rot_z(0.5 * k, (3.0 * (k % 3) - 3.0, 3.0 * (k // 3) - 1.5, 0.0), scale=0.8 + 0.1 * k).astype(np.float32))
    c = render_scene(flat.build())
    assert np.sqrt(((c[..., :3] - b[..., :3]) ** 2).mean()) > 3 * np.sqrt((diff ** 2).mean())


def test_scene_dump_round_trips_instances(tmp_path):
    from stbvh import render_dump
    P, T = box_mesh((2.0, 0, 0))
    xs = np.stack([rot_z(0.0), rot_z(2.5, (0, 1, 0))]).astype(np.float32)
    cam = np.eye(4)
    cam[:3, 3] = (0, 0, 10)
    path = str(tmp_path / "inst.npz")
    render_dump.save_dump(path, [{"type": "triangles", "positions": P[None], "indices": T, "transforms": xs,
                                  "time_range": (0.0, 1.0)}],
                          {"transforms": cam, "width": 8, "height": 8}, None, None, {})
    d = render_dump.load_dump(path)
    assert d["geometries"][0]["transforms"].shape == (2, 4, 4)
    accel = render_dump.build_scene(d)
    direct = stbvh.Scene()
    ps = stbvh.Scene()
    ps.add_triangles(P[None], T)
    direct.add_instance(ps.build(), xs)
    org = np.tile(np.array([[1.0, 1.5, 5.0]], np.float32), (5, 1))
    d_ = np.tile(np.array([[0, 0, -1]], np.float32), (5, 1))
    times = np.linspace(0, 1, 5).astype(np.float32)
    a, b = accel.intersect(org, d_, times), direct.build().intersect(org, d_, times)
    assert accel.stats["instances"] == 1 and np.isfinite(a["t"]).any() and not np.isfinite(a["t"]).all()
    np.testing.assert_array_equal(a["t"], b["t"])
    np.testing.assert_array_equal(a["inst_id"], b["inst_id"])


def test_scene_dump_round_trips_curve_instances(tmp_path):
    """A curve prototype with transform motion (particle hair on a moving emitter) survives a dump."""
    from stbvh import render_dump
    P = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0]], np.float32)
    S = np.array([[0, 1], [1, 2]], np.int32)
    R = np.array([0.2, 0.1, 0.0], np.float32)
    xs = np.stack([rot_z(0.0, (1, 0, 0)), rot_z(2.0, (1, 0, 0))]).astype(np.float32)
    cam = np.eye(4)
    path = str(tmp_path / "curve_inst.npz")
    render_dump.save_dump(path, [{"type": "curves", "positions": P[None], "indices": S, "radii": R,
                                  "transforms": xs, "time_range": (0.0, 1.0)}],
                          {"transforms": cam, "width": 8, "height": 8}, None, None, {})
    accel = render_dump.build_scene(render_dump.load_dump(path))
    ps = stbvh.Scene()
    ps.add_curves(P[None], S, R)
    direct = stbvh.Scene()
    direct.add_instance(ps.build(), xs)
    org = np.tile(np.array([[1.0, -5.0, 0.5]], np.float32), (5, 1))
    d_ = np.tile(np.array([[0, 1, 0]], np.float32), (5, 1))
    times = np.linspace(0, 1, 5).astype(np.float32)
    a, b = accel.intersect(org, d_, times), direct.build().intersect(org, d_, times)
    assert accel.stats["instances"] == 1 and np.isfinite(a["t"]).all()
    np.testing.assert_array_equal(a["t"], b["t"])

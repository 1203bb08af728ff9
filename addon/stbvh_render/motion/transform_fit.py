"""How far the renderer's interpolation of a few transform samples strays from the dense motion.

An instance's transform samples are interpolated as Cycles' decomposed transforms (native
``transform_motion.h``): each sample split into translation, rotation quaternion and scale/shear
(polar decomposition, a mirror moved into the scale), consecutive quaternions put on one hemisphere,
then translation and scale lerped and rotation slerped. Auto steps for such tracks must measure this
interpolation, not the chord between vertex positions: a wheel spinning at constant speed follows its
arc exactly with a few samples, where chords need dozens.
"""

import numpy as np


def decompose(matrices):
    """Cycles' transform_decompose of float64 [D, 4, 4]: (unit quaternions [D, 4] as w, x, y, z,
    translations [D, 3], scale/shear [D, 3, 3]) with M = T * R * S. Singular matrices give garbage; the
    caller only fits invertible tracks."""
    m = np.asarray(matrices, np.float64)
    lin = m[:, :3, :3]
    u, _, vt = np.linalg.svd(lin)
    rot = u @ vt                               # the orthogonal polar factor, det = sign(det M)
    rot[np.linalg.det(rot) < 0] *= -1.0        # a mirror goes into the scale, as Cycles
    scale = np.transpose(rot, (0, 2, 1)) @ lin
    return matrix_to_quat(rot), m[:, :3, 3].copy(), scale


def matrix_to_quat(r):
    """Unit quaternions [D, 4] (w, x, y, z) of rotation matrices [D, 3, 3] (Shepperd's method, as native)."""
    q = np.empty((len(r), 4))
    tr = r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]
    for i in range(len(r)):
        a = r[i]
        if tr[i] > 0:
            s = np.sqrt(tr[i] + 1.0) * 2
            q[i] = (0.25 * s, (a[2, 1] - a[1, 2]) / s, (a[0, 2] - a[2, 0]) / s, (a[1, 0] - a[0, 1]) / s)
        elif a[0, 0] > a[1, 1] and a[0, 0] > a[2, 2]:
            s = np.sqrt(1.0 + a[0, 0] - a[1, 1] - a[2, 2]) * 2
            q[i] = ((a[2, 1] - a[1, 2]) / s, 0.25 * s, (a[0, 1] + a[1, 0]) / s, (a[0, 2] + a[2, 0]) / s)
        elif a[1, 1] > a[2, 2]:
            s = np.sqrt(1.0 + a[1, 1] - a[0, 0] - a[2, 2]) * 2
            q[i] = ((a[0, 2] - a[2, 0]) / s, (a[0, 1] + a[1, 0]) / s, 0.25 * s, (a[1, 2] + a[2, 1]) / s)
        else:
            s = np.sqrt(1.0 + a[2, 2] - a[0, 0] - a[1, 1]) * 2
            q[i] = ((a[1, 0] - a[0, 1]) / s, (a[0, 2] + a[2, 0]) / s, (a[1, 2] + a[2, 1]) / s, 0.25 * s)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def quat_to_matrix(q):
    """Rotation matrices [N, 3, 3] of unit quaternions [N, 4] (w, x, y, z)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def same_hemisphere(q):
    """Quaternions [K, 4] flipped so that each lies on the hemisphere of the one before (the shorter arc)."""
    d = np.einsum("ij,ij->i", q[:-1], q[1:])
    sign = np.concatenate([[1.0], np.cumprod(np.where(d < 0, -1.0, 1.0))])
    return q * sign[:, None]


def quat_interpolate(a, b, t):
    """Cycles' quat_interpolate of quaternion rows a, b [N, 4] at fractions t [N]: nlerp when nearly equal,
    else the great arc."""
    c = np.einsum("ij,ij->i", a, b)
    near = c > 0.9995
    lerp = a * (1 - t)[:, None] + b * t[:, None]
    lerp /= np.linalg.norm(lerp, axis=1, keepdims=True)
    theta = np.arccos(np.clip(c, -1.0, 1.0))
    perp = b - a * c[:, None]
    n = np.linalg.norm(perp, axis=1, keepdims=True)
    perp = perp / np.where(n > 0, n, 1.0)
    arc = a * np.cos(theta * t)[:, None] + perp * np.sin(theta * t)[:, None]
    return np.where(near[:, None], lerp, arc)


def interpolated_matrices(decomposed, n):
    """The [D, 3, 4] transforms the renderer uses at the D dense times when it keeps n equidistant samples
    of them (n - 1 must divide D - 1); ``decomposed`` is :func:`decompose` of the D dense matrices."""
    quats, trans, scale = decomposed
    D = len(quats)
    stride = (D - 1) // (n - 1)
    keys = np.arange(0, D, stride)
    kq = same_hemisphere(quats[keys])
    j = np.arange(D)
    seg = np.minimum(j // stride, n - 2)
    f = (j - seg * stride) / float(stride)
    q = quat_interpolate(kq[seg], kq[seg + 1], f)
    t = trans[keys][seg] * (1 - f)[:, None] + trans[keys][seg + 1] * f[:, None]
    s = scale[keys][seg] * (1 - f)[:, None, None] + scale[keys][seg + 1] * f[:, None, None]
    out = np.empty((D, 3, 4))
    out[:, :, :3] = quat_to_matrix(q) @ s
    out[:, :, 3] = t
    return out


def decomposed_error(matrices, n, corners, decomposed=None):
    """Largest distance, over the D dense times and the box ``corners`` [8, 3], between the dense motion
    (``matrices`` [D, 4, 4]) and the renderer's interpolation of n of its samples (n >= 2). The error of an
    affine map is affine in the point, so the corners bound it over the whole box."""
    m = np.asarray(matrices, np.float64)
    fit = interpolated_matrices(decompose(m) if decomposed is None else decomposed, n)
    diff = np.einsum("dij,pj->dpi", fit[:, :, :3] - m[:, :3, :3], corners) + (fit[:, :, 3] - m[:, :3, 3])[:, None]
    return float(np.sqrt((diff * diff).sum(-1)).max())

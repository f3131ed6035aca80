"""Self-collision avoidance in the IK step: pair distances and their velocity-damper rows.

Each collision body is a capsule (a segment along its local z axis, swept by a sphere) or a
box (:mod:`motion_graph.ik.collision_model` fits them to the URDF's collision geometry).
For every pair of bodies that can touch, :func:`pair_rows` computes the distance ``d`` [m],
the closest points ``p_A``, ``p_B`` and the unit normal ``n`` from A to B, and, when ``d`` is
below the influence distance ``d_i``, the row of the distance rate

    ḋ = nᵀ (v_B(p_B) - v_A(p_A)) = J_d dq

with the velocity-damper bound (Faverjon and Tournassoud's; mc_rtc's collision constraint
and mink's collision-avoidance limit are the same kind)

    J_d dq >= -k (d - d_s)

(``k`` :attr:`IkSettings.collision_gain` [1/s], ``d_s`` :attr:`IkSettings.collision_margin_m`):
the bodies may approach at most at a rate proportional to what is left of the margin, so
the distance decays exponentially toward ``d_s`` and never crosses it (to first order); a
pair already inside the margin is pushed apart at ``k (d_s - d)``, at most
:data:`ESCAPE_MPS` (a start inside another link, from a measured posture, moves out in
about a second instead of jumping at the joints' speed limits). The step makes a violated
bound an equality at the top of the task hierarchy (:mod:`motion_graph.ik.kernel`).

Distances: capsule-capsule from the segments' closest points (Ericson, *Real-Time Collision
Detection*, 5.1.9); capsule-box by minimising the signed point-box distance along the
segment (convex in the segment parameter: golden-section search to 1e-9 of the length).
Penetration gives a negative distance (signed for capsule-box, the segments' distance minus
the radii for capsule-capsule). The bodies' bounding capsules skip pairs farther apart than
``d_i`` before any of that (the bodies' bounding capsules: a box's contains it), and for a
capsule-box pair so does their gap along six axes (:func:`box_gap`).
"""

from __future__ import annotations

import math

import numpy as np

from motion_graph.geometry import FloatArray
from motion_graph.ik.layout import P_DAMPER, P_INFLUENCE, P_SAFETY, IntArray
from motion_graph.jit import ahead, njit

#: Pair modes of the pair table: two capsules, a capsule (first) and a box (second).
CAP_CAP, CAP_BOX = 0, 1
#: Columns of the per-body float table: the frame-to-body transform (16, row-major), the
#: capsule radius and half-length [m], the box half extents [m], the bounding radius [m].
G_OFF, G_RAD, G_HALF, G_BOX, G_BOUND, N_GEO = 0, 16, 17, 18, 21, 22
_GOLD = 0.5 * (math.sqrt(5.0) - 1.0)
#: Fastest a pair inside the margin is pushed apart [m/s]: a start in penetration (a
#: measured posture the body really has) moves out gently, not at the joints' speed limits.
ESCAPE_MPS = 0.02


@njit
def dot3(a: FloatArray, b: FloatArray) -> float:
    """``a · b`` of two 3-vectors (numba's ``np.dot`` would need a BLAS)."""
    return float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


@njit
def rot_apply(rot: FloatArray, v: FloatArray, transpose: bool) -> FloatArray:
    """``R v`` (or ``Rᵀ v``) for a 3 x 3 ``rot``."""
    out = np.empty(3)
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += (rot[k, i] if transpose else rot[i, k]) * v[k]
        out[i] = acc
    return out


@njit
def segment_closest(
    p1: FloatArray, q1: FloatArray, p2: FloatArray, q2: FloatArray
) -> tuple[float, float]:
    """Parameters ``(s, t)`` in [0, 1] of the closest points of segments p1-q1 and p2-q2."""
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = dot3(d1, d1)
    e = dot3(d2, d2)
    f = dot3(d2, r)
    eps = 1e-18
    if a <= eps and e <= eps:
        return 0.0, 0.0
    if a <= eps:
        return 0.0, min(max(f / e, 0.0), 1.0)
    c = dot3(d1, r)
    if e <= eps:
        return min(max(-c / a, 0.0), 1.0), 0.0
    b = dot3(d1, d2)
    denom = a * e - b * b
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return min(max(-c / a, 0.0), 1.0), 0.0
    if t > 1.0:
        return min(max((b - c) / a, 0.0), 1.0), 1.0
    return s, t


@njit
def segment_gap(seg: FloatArray, i: int, k: int) -> float:
    """Distance [m] between the segments ``seg[i]`` and ``seg[k]`` ((2, 3) each).

    No arrays are made: this is the broad phase of :func:`pair_rows`.
    """
    p1x, p1y, p1z = seg[i, 0, 0], seg[i, 0, 1], seg[i, 0, 2]
    p2x, p2y, p2z = seg[k, 0, 0], seg[k, 0, 1], seg[k, 0, 2]
    d1x, d1y, d1z = seg[i, 1, 0] - p1x, seg[i, 1, 1] - p1y, seg[i, 1, 2] - p1z
    d2x, d2y, d2z = seg[k, 1, 0] - p2x, seg[k, 1, 1] - p2y, seg[k, 1, 2] - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-18
    s = 0.0
    t = 0.0
    if a <= eps and e <= eps:
        pass
    elif a <= eps:
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    wx = rx + s * d1x - t * d2x
    wy = ry + s * d1y - t * d2y
    wz = rz + s * d1z - t * d2z
    return math.sqrt(wx * wx + wy * wy + wz * wz)


@njit
def box_gap(seg: FloatArray, i: int, tb: FloatArray, gb: FloatArray) -> float:
    """A lower bound [m] of the distance from segment ``seg[i]`` to a box (pose ``tb``).

    The largest gap between the segment's and the box's extents along one of six axes: the
    box's three, and the segment's direction crossed with each of them (near an edge or a
    corner). The distance of two convex sets is at least their gap along any direction; 0
    where they overlap along all six. No arrays are made: a broad phase of
    :func:`pair_rows` tighter than the box's bounding capsule (a torso's reaches well past
    its faces).
    """
    ox, oy, oz = tb[0, 3], tb[1, 3], tb[2, 3]
    ux, uy, uz = seg[i, 0, 0] - ox, seg[i, 0, 1] - oy, seg[i, 0, 2] - oz
    vx, vy, vz = seg[i, 1, 0] - ox, seg[i, 1, 1] - oy, seg[i, 1, 2] - oz
    dx, dy, dz = vx - ux, vy - uy, vz - uz
    hx, hy, hz = gb[G_BOX], gb[G_BOX + 1], gb[G_BOX + 2]
    best = 0.0
    for k in range(3):
        ax, ay, az = tb[0, k], tb[1, k], tb[2, k]  # the box's axis k, in the world
        u = ux * ax + uy * ay + uz * az
        v = vx * ax + vy * ay + vz * az
        h = gb[G_BOX + k]
        g = max(min(u, v) - h, -h - max(u, v))
        if g > best:
            best = g
        # n = d x axis_k: the segment projects to one point, the box to +-sum h_j |n . e_j|
        nx, ny, nz = dy * az - dz * ay, dz * ax - dx * az, dx * ay - dy * ax
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nn > 1e-12:
            w = 0.0
            for j, hj in ((0, hx), (1, hy), (2, hz)):
                w += hj * abs(nx * tb[0, j] + ny * tb[1, j] + nz * tb[2, j])
            g = (abs(ux * nx + uy * ny + uz * nz) - w) / nn
            if g > best:
                best = g
    return best


@njit
def point_box(p: FloatArray, h: FloatArray, closest: FloatArray) -> float:
    """Signed distance [m] of point ``p`` to the box ``|x_i| <= h_i`` (box coordinates).

    Writes the closest point of the box's surface into ``closest``. Negative inside.
    """
    inside = True
    for i in range(3):
        if abs(p[i]) > h[i]:
            inside = False
    if not inside:
        s = 0.0
        for i in range(3):
            c = min(max(p[i], -h[i]), h[i])
            closest[i] = c
            s += (p[i] - c) ** 2
        return math.sqrt(s)
    best = -math.inf
    axis = 0
    for i in range(3):
        g = abs(p[i]) - h[i]
        if g > best:
            best, axis = g, i
    for i in range(3):
        closest[i] = p[i]
    closest[axis] = h[axis] if p[axis] >= 0.0 else -h[axis]
    return best


@njit
def point_box_sd(x: float, y: float, z: float, hx: float, hy: float, hz: float) -> float:
    """Signed distance [m] of point (x, y, z) to the box ``|x_i| <= h_i`` (scalars only)."""
    qx, qy, qz = abs(x) - hx, abs(y) - hy, abs(z) - hz
    ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
    outside = math.sqrt(ox * ox + oy * oy + oz * oz)
    return outside + min(max(qx, max(qy, qz)), 0.0)


@njit
def segment_box(
    a: FloatArray, b: FloatArray, h: FloatArray, on_seg: FloatArray, on_box: FloatArray
) -> float:
    """Smallest signed distance [m] of segment a-b to the box ``|x_i| <= h_i`` (box coords).

    Writes the segment's closest point and the box surface point into ``on_seg``, ``on_box``.
    """
    ax, ay, az = a[0], a[1], a[2]
    ex, ey, ez = b[0] - ax, b[1] - ay, b[2] - az
    hx, hy, hz = h[0], h[1], h[2]
    lo, hi = 0.0, 1.0
    x1 = hi - _GOLD * (hi - lo)
    x2 = lo + _GOLD * (hi - lo)
    f1 = point_box_sd(ax + x1 * ex, ay + x1 * ey, az + x1 * ez, hx, hy, hz)
    f2 = point_box_sd(ax + x2 * ex, ay + x2 * ey, az + x2 * ez, hx, hy, hz)
    while hi - lo > 1e-9:
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _GOLD * (hi - lo)
            f1 = point_box_sd(ax + x1 * ex, ay + x1 * ey, az + x1 * ez, hx, hy, hz)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _GOLD * (hi - lo)
            f2 = point_box_sd(ax + x2 * ex, ay + x2 * ey, az + x2 * ez, hx, hy, hz)
    best_t = 0.5 * (lo + hi)
    best = point_box_sd(ax + best_t * ex, ay + best_t * ey, az + best_t * ez, hx, hy, hz)
    d0 = point_box_sd(ax, ay, az, hx, hy, hz)  # the ends (the search never evaluates them)
    if d0 < best:
        best, best_t = d0, 0.0
    d1 = point_box_sd(ax + ex, ay + ey, az + ez, hx, hy, hz)
    if d1 < best:
        best, best_t = d1, 1.0
    on_seg[0], on_seg[1], on_seg[2] = ax + best_t * ex, ay + best_t * ey, az + best_t * ez
    point_box(on_seg, h, on_box)
    return best


@njit
def body_poses(
    joint_h: FloatArray, geo_joint: IntArray, geo: FloatArray, out: FloatArray
) -> None:
    """World pose (4, 4) of every collision body into ``out`` (bodies, 4, 4).

    A body's pose is its joint's world pose (row ``geo_joint`` of ``joint_h``; joint 0 is
    the world) times its offset.
    """
    for g in range(geo_joint.shape[0]):
        a = joint_h[geo_joint[g]]
        o = out[g]
        for r in range(3):  # a · offset, the offset's 16 entries row by row in the table
            for c in range(4):
                k = G_OFF + c
                acc = a[r, 0] * geo[g, k] + a[r, 1] * geo[g, k + 4] + a[r, 2] * geo[g, k + 8]
                if c == 3:
                    acc += a[r, 3]
                o[r, c] = acc
        o[3, 0], o[3, 1], o[3, 2], o[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit
def pair_distance(
    ta: FloatArray, ga: FloatArray, tb: FloatArray, gb: FloatArray, mode: int,
    pa: FloatArray, pb: FloatArray, nrm: FloatArray,
) -> float:  # fmt: skip
    """Distance [m] of one pair (A a capsule; B a capsule or a box), its points and normal.

    Args:
        ta: World pose of A (4, 4).
        ga: A's row of the body table.
        tb: World pose of B.
        gb: B's row.
        mode: :data:`CAP_CAP` or :data:`CAP_BOX`.
        pa: Receives A's closest point (world) [m].
        pb: Receives B's closest point.
        nrm: Receives the unit normal from A to B.
    """
    ra, ha = ga[G_RAD], ga[G_HALF]
    a0 = ta[:3, 3] - ha * ta[:3, 2]
    a1 = ta[:3, 3] + ha * ta[:3, 2]
    if mode == CAP_CAP:
        rb, hb = gb[G_RAD], gb[G_HALF]
        b0 = tb[:3, 3] - hb * tb[:3, 2]
        b1 = tb[:3, 3] + hb * tb[:3, 2]
        s, t = segment_closest(a0, a1, b0, b1)
        ca = a0 + s * (a1 - a0)
        cb = b0 + t * (b1 - b0)
        dv = cb - ca
        dn = math.sqrt(dot3(dv, dv))
        if dn > 1e-12:
            nrm[:] = dv / dn
        else:  # the segments cross: any direction across both
            cr = np.cross(a1 - a0, b1 - b0)
            cn = math.sqrt(dot3(cr, cr))
            nrm[:] = cr / cn if cn > 1e-12 else np.array([1.0, 0.0, 0.0])
        pa[:] = ca + ra * nrm
        pb[:] = cb - rb * nrm
        return float(dn - ra - rb)
    rot = tb[:3, :3]
    org = tb[:3, 3]
    la = rot_apply(rot, a0 - org, True)  # the segment in box coordinates
    lb = rot_apply(rot, a1 - org, True)
    on_seg = np.empty(3)
    on_box = np.empty(3)
    d = segment_box(la, lb, gb[G_BOX : G_BOX + 3], on_seg, on_box)
    dv = on_box - on_seg  # from the segment to the box (also when inside: toward the face)
    dn = math.sqrt(dot3(dv, dv))
    ln = dv / dn if dn > 1e-12 else -on_seg / max(math.sqrt(dot3(on_seg, on_seg)), 1e-12)
    if d < 0.0:  # inside: the face point is where the segment must go out, A moves against it
        ln = -ln
    wn = rot_apply(rot, ln, False)
    nrm[:] = wn
    pa[:] = rot_apply(rot, on_seg, False) + org + ra * wn
    pb[:] = rot_apply(rot, on_box, False) + org
    return float(d - ra)


@njit
def pair_rows(
    joint_h: FloatArray,
    jac: FloatArray,
    geo_joint: IntArray,
    geo: FloatArray,
    geo_sup: FloatArray,
    pairs: IntArray,
    par: FloatArray,
    jc: FloatArray,
    bc: FloatArray,
    cand: IntArray,
    dist: FloatArray,
) -> int:
    """The velocity-damper rows of the pairs within the influence distance.

    Args:
        joint_h: Homogeneous world poses of the joints (njoints, 4, 4) at the posture.
        jac: World joint Jacobians ``J_O`` (6, n) at the same posture.
        geo_joint: Per body, its joint (0: the world, for bodies of the fixed base).
        geo: The body table (bodies, :data:`N_GEO`).
        geo_sup: Per body, 1.0 for the joints that move it (bodies, n).
        pairs: The pair table (pairs, 3): body A, body B, mode.
        par: Scalar parameters (margin, influence distance, damper gain).
        jc: Receives the rows ``J_d`` (pairs, n), the first ``count`` used.
        bc: Receives their bounds ``-k (d - d_s)`` [m/s].
        cand: Receives the pair index of each row.
        dist: Receives each pair's distance [m] (the bounding-sphere gap, a lower bound, for
            pairs skipped by it).

    Returns:
        ``count``, the number of rows.
    """
    ng = geo_joint.shape[0]
    n = jac.shape[1]
    poses = np.empty((ng, 4, 4))
    body_poses(joint_h, geo_joint, geo, poses)
    seg = np.empty((ng, 2, 3))  # each body's (bounding) capsule segment, world frame
    for g in range(ng):
        hz = geo[g, G_HALF]
        for i in range(3):
            seg[g, 0, i] = poses[g, i, 3] - hz * poses[g, i, 2]
            seg[g, 1, i] = poses[g, i, 3] + hz * poses[g, i, 2]
    d_i, d_s, k = par[P_INFLUENCE], par[P_SAFETY], par[P_DAMPER]
    pa = np.empty(3)
    pb = np.empty(3)
    nrm = np.empty(3)
    count = 0
    for c in range(pairs.shape[0]):
        ia, ib, mode = pairs[c, 0], pairs[c, 1], pairs[c, 2]
        # The (bounding) capsules contain the bodies: their distance is a lower bound;
        # for a box, so is the gap along six axes (tighter than its bounding capsule).
        gap = segment_gap(seg, ia, ib) - geo[ia, G_RAD] - geo[ib, G_RAD]
        if gap < d_i and mode == CAP_BOX:
            gap = max(gap, box_gap(seg, ia, poses[ib], geo[ib]) - geo[ia, G_RAD])
        if gap >= d_i:
            dist[c] = gap
            continue
        d = pair_distance(poses[ia], geo[ia], poses[ib], geo[ib], mode, pa, pb, nrm)
        dist[c] = d
        if not d < d_i:  # also skips NaN
            continue
        # ḋ = n·v_B(p_B) - n·v_A(p_A); n·v(p) is (n, p × n) on J_O.
        xa = np.cross(pa, nrm)
        xb = np.cross(pb, nrm)
        for j in range(n):
            va = 0.0
            vb = 0.0
            for i in range(3):
                va += nrm[i] * jac[i, j] + xa[i] * jac[3 + i, j]
                vb += nrm[i] * jac[i, j] + xb[i] * jac[3 + i, j]
            jc[count, j] = vb * geo_sup[ib, j] - va * geo_sup[ia, j]
        bound = -k * (d - d_s)
        bc[count] = bound if bound <= ESCAPE_MPS else ESCAPE_MPS
        cand[count] = c
        count += 1
    return count


# the ahead-of-time build when it runs (motion_graph.aot)
pair_rows = ahead(pair_rows)

"""Rigid-body maths on Python floats, for per-tick code: rotations as nine floats, quaternions.

For single 3-vectors, 3 x 3 rotations and quaternions, Python float arithmetic is several
times cheaper than numpy calls on tiny arrays, so the graph's nodes, the frame buffer and
the trajectories use these forms. The numpy functions of :mod:`motion_graph.geometry`
(``log3``, ``exp3``, ``matrix_to_quat_xyzw``, ...) are wrappers of the same functions: each
formula exists once.

Quaternions are in ROS order ``(x, y, z, w)``; a transform ``(p, q)`` named ``T_a_from_b``
maps a point in frame b to frame a: ``x_a = R(q) x_b + p``.
"""

from __future__ import annotations

import math

from motion_graph.geometry.types import EPS, IDENTITY9, GeometryError, Quat, Rot9, Rows, Vec3

SMALL_ANGLE = 1.0e-4
"""Rotation angle below which ``log3``/``exp3`` use their Taylor series [rad]."""

NEAR_PI_COS = -0.9
"""``cos(angle)`` below which ``log3`` takes the axis from the symmetric part (angle near pi)."""


# ------------------------------------------------------------------ rotations as rows
def quat_rows(x: float, y: float, z: float, w: float) -> Rows:
    """Rotation matrix rows of a unit quaternion."""
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)),
        (2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)),
        (2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)),
    )



def quat_floats(m: Rows) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w)``, ``w >= 0``, of a rotation given as rows (Shepperd)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = m
    tr = r00 + r11 + r22
    if tr >= r00 and tr >= r11 and tr >= r22:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        w, x, y, z = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        w, x, y, z = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))
        w, x, y, z = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))
        w, x, y, z = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    return x / n, y / n, z / n, w / n



def exp3_floats(wx: float, wy: float, wz: float) -> Rows:
    """Rotation rows of the rotation vector ``(wx, wy, wz)`` [rad] (Rodrigues' formula)."""
    th2 = wx * wx + wy * wy + wz * wz
    if th2 < SMALL_ANGLE * SMALL_ANGLE:
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0  # sin(th) / th
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0  # (1 - cos(th)) / th^2
    else:
        th = math.sqrt(th2)
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    # R = I + a [w]x + b [w]x^2, with [w]x^2 = w w^T - th2 I.
    bxy, bxz, byz = b * wx * wy, b * wx * wz, b * wy * wz
    return (
        (1.0 + b * (wx * wx - th2), bxy - a * wz, bxz + a * wy),
        (bxy + a * wz, 1.0 + b * (wy * wy - th2), byz - a * wx),
        (bxz - a * wy, byz + a * wx, 1.0 + b * (wz * wz - th2)),
    )



def log3_floats(m: Rows) -> tuple[float, float, float]:
    """The rotation vector [rad] (angle in [0, pi]) of a rotation given as rows."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = m
    c = max(-1.0, min(1.0, 0.5 * (r00 + r11 + r22 - 1.0)))
    vx, vy, vz = r21 - r12, r02 - r20, r10 - r01  # 2 sin(th) * axis
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    th = math.atan2(s, c)
    if th < SMALL_ANGLE:
        k = 0.5 * (1.0 + th * th / 6.0)  # th / (2 sin th)
        return vx * k, vy * k, vz * k
    if c > NEAR_PI_COS:
        k = th / (2.0 * s)
        return vx * k, vy * k, vz * k
    # Near a half turn sin(th) is tiny: take the axis from the symmetric part,
    # (R + R^T) / 2 - c I = (1 - c) a a^T, and its sign from the antisymmetric part.
    d = 1.0 - c
    b00, b11, b22 = (r00 - c) / d, (r11 - c) / d, (r22 - c) / d
    if b00 >= b11 and b00 >= b22:
        ax = math.sqrt(max(b00, 0.0))
        ay, az = (r01 + r10) / (2.0 * d * ax), (r02 + r20) / (2.0 * d * ax)
    elif b11 >= b22:
        ay = math.sqrt(max(b11, 0.0))
        ax, az = (r01 + r10) / (2.0 * d * ay), (r12 + r21) / (2.0 * d * ay)
    else:
        az = math.sqrt(max(b22, 0.0))
        ax, ay = (r02 + r20) / (2.0 * d * az), (r12 + r21) / (2.0 * d * az)
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if ax * vx + ay * vy + az * vz < 0.0:
        n = -n
    k = th / n
    return ax * k, ay * k, az * k



# ------------------------------------------------------------------ rotations as nine floats
def rows9(m: Rot9) -> Rows:
    """Nine row-major floats as nested rows."""
    return (m[0:3], m[3:6], m[6:9])



def rotate9(R: Rot9, v: Vec3) -> Vec3:
    """``R @ v`` for a rotation given as nine row-major floats."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    x, y, z = v
    return (
        r00 * x + r01 * y + r02 * z,
        r10 * x + r11 * y + r12 * z,
        r20 * x + r21 * y + r22 * z,
    )


def mul9(a: Rot9, b: Rot9) -> Rot9:
    """``a @ b`` for rotations given as nine row-major floats."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return (
        a00 * b00 + a01 * b10 + a02 * b20,
        a00 * b01 + a01 * b11 + a02 * b21,
        a00 * b02 + a01 * b12 + a02 * b22,
        a10 * b00 + a11 * b10 + a12 * b20,
        a10 * b01 + a11 * b11 + a12 * b21,
        a10 * b02 + a11 * b12 + a12 * b22,
        a20 * b00 + a21 * b10 + a22 * b20,
        a20 * b01 + a21 * b11 + a22 * b21,
        a20 * b02 + a21 * b12 + a22 * b22,
    )


def slerp_flat(Ra: Rot9, Rb: Rot9, t: float) -> Rot9:
    """:func:`~motion_graph.geometry.slerp_matrix` on nine row-major floats per rotation.

    Args:
        Ra: Rotation at t = 0, nine row-major floats.
        Rb: Rotation at t = 1.
        t: Blend (dimensionless).

    Returns:
        The interpolated rotation, nine row-major floats (``Ra`` itself when ``Ra == Rb``).
    """
    if Ra == Rb:
        return Ra
    x, y, z, w = quat_slerp(quat_floats(rows9(Ra)), quat_floats(rows9(Rb)), t)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = quat_rows(x, y, z, w)
    return (r00, r01, r02, r10, r11, r12, r20, r21, r22)


def quat_slerp(qa: Quat, qb: Quat, t: float) -> Quat:
    """Spherical linear interpolation of unit quaternions along the shorter arc.

    ``t = 0`` gives ``qa``, ``t = 1`` gives ``qb`` (or ``-qb``: the same rotation); ``t``
    outside [0, 1] extrapolates. For rotations a half turn apart both arcs are shortest;
    the one taken is deterministic but unspecified.

    Returns:
        The interpolated unit quaternion.
    """
    ax, ay, az, aw = qa
    bx, by, bz, bw = qb
    d = ax * bx + ay * by + az * bz + aw * bw
    if d < 0.0:  # q and -q are the same rotation: take the short way
        bx, by, bz, bw, d = -bx, -by, -bz, -bw, -d
    half = math.acos(d) if d < 1.0 else 0.0  # half the rotation angle between them [rad]
    if half < 1.0e-6:
        ka, kb = 1.0 - t, t  # error of order half^2, below 1e-12
    else:
        s = math.sin(half)
        ka, kb = math.sin((1.0 - t) * half) / s, math.sin(t * half) / s
    x, y, z, w = ka * ax + kb * bx, ka * ay + kb * by, ka * az + kb * bz, ka * aw + kb * bw
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return (x / n, y / n, z / n, w / n)


def look_at_flat(
    direction: tuple[float, float, float],
    up: tuple[float, float, float] = (0.0, 0.0, 1.0),
    horizontal: bool = False,
    fallback: Rot9 | None = None,
) -> Rot9:
    """:func:`look_at_matrix` on floats: rotations as nine row-major floats.

    Args:
        direction: Where x should point (any length) [m].
        up: The preferred z direction (any non-zero length).
        horizontal: Turn about ``up`` only.
        fallback: Rotation used as :func:`look_at_matrix` describes; identity when None.

    Returns:
        The rotation, nine row-major floats; ``fallback`` itself (the same object, or
        :data:`IDENTITY9` when None) when the direction gives no x axis.

    Raises:
        GeometryError: ``up`` is zero.
    """
    dx, dy, dz = direction
    ux, uy, uz = up
    nu = math.sqrt(ux * ux + uy * uy + uz * uz)
    if nu < EPS:
        raise GeometryError("look_at_matrix: the up vector is zero")
    ux, uy, uz = ux / nu, uy / nu, uz / nu
    if horizontal:
        k = dx * ux + dy * uy + dz * uz
        dx, dy, dz = dx - k * ux, dy - k * uy, dz - k * uz
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n < EPS:
        return IDENTITY9 if fallback is None else fallback
    xx, xy, xz = dx / n, dy / n, dz / n
    k = ux * xx + uy * xy + uz * xz
    zx, zy, zz = ux - k * xx, uy - k * xy, uz - k * xz
    nz = math.sqrt(zx * zx + zy * zy + zz * zz)
    if nz < 1.0e-6:
        # Looking along up (only possible without horizontal): borrow the fallback's heading.
        if fallback is None:
            fx, fy, fz, gx, gy, gz = 1.0, 0.0, 0.0, 0.0, 0.0, 1.0
        else:
            fx, fy, fz = fallback[0], fallback[3], fallback[6]
            gx, gy, gz = fallback[2], fallback[5], fallback[8]
        j = fx * xx + fy * xy + fz * xz
        px, py, pz = fx - j * xx, fy - j * xy, fz - j * xz
        if math.sqrt(px * px + py * py + pz * pz) < 1.0e-6:
            j = gx * xx + gy * xy + gz * xz
            zx, zy, zz = gx - j * xx, gy - j * xy, gz - j * xz
        else:
            zx, zy, zz = -k * px, -k * py, -k * pz
        nz = math.sqrt(zx * zx + zy * zy + zz * zz)
    zx, zy, zz = zx / nz, zy / nz, zz / nz
    # y = z x x
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return (xx, yx, zx, xy, yy, zy, xz, yz, zz)


def yaw_flat(dx: float, dy: float, fallback: Rot9) -> Rot9:
    """The yaw rotation that turns x toward the horizontal direction ``(dx, dy)``.

    ``fallback`` itself when the direction is zero. For a ``fallback`` that is a pure yaw
    this is ``look_at_flat((dx, dy, 0), horizontal=True, fallback=fallback)``, cheaper.
    """
    n = math.sqrt(dx * dx + dy * dy)
    if n < EPS:
        return fallback
    c, s = dx / n, dy / n
    return (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


# ------------------------------------------------------------------ quaternions and (p, q)
def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a * b`` (rotation ``b`` first, then ``a``)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """Rotate the vector ``v`` by the unit quaternion ``q``."""
    x, y, z, w = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def compose_pq(p_ab: Vec3, q_ab: Quat, p_bc: Vec3, q_bc: Quat) -> tuple[Vec3, Quat]:
    """Chain ``T_a_from_c = T_a_from_b * T_b_from_c``.

    Args:
        p_ab: Position of b in a [m].
        q_ab: Rotation of b in a.
        p_bc: Position of c in b [m].
        q_bc: Rotation of c in b.

    Returns:
        Position [m] and rotation of c in a.
    """
    # quat_rotate and quat_mul written out: this runs once per edge of every TF lookup,
    # and the two calls cost about 40 % of it.
    x, y, z, w = q_ab
    vx, vy, vz = p_bc
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    bx, by, bz, bw = q_bc
    return (
        (
            p_ab[0] + vx + w * tx + (y * tz - z * ty),
            p_ab[1] + vy + w * ty + (z * tx - x * tz),
            p_ab[2] + vz + w * tz + (x * ty - y * tx),
        ),
        (
            w * bx + x * bw + y * bz - z * by,
            w * by - x * bz + y * bw + z * bx,
            w * bz + x * by - y * bx + z * bw,
            w * bw - x * bx - y * by - z * bz,
        ),
    )


def relative_pq(p_ab: Vec3, q_ab: Quat, p_ac: Vec3, q_ac: Quat) -> tuple[Vec3, Quat]:
    """``T_b_from_c = inverse(T_a_from_b) * T_a_from_c`` (``q_ab`` must be a unit quaternion).

    Args:
        p_ab: Position of b in a [m].
        q_ab: Rotation of b in a.
        p_ac: Position of c in a [m].
        q_ac: Rotation of c in a.

    Returns:
        Position [m] and rotation of c in b.
    """
    q_ba = (-q_ab[0], -q_ab[1], -q_ab[2], q_ab[3])
    d = (p_ac[0] - p_ab[0], p_ac[1] - p_ab[1], p_ac[2] - p_ab[2])
    return quat_rotate(q_ba, d), quat_mul(q_ba, q_ac)


def invert_pq(p_ab: Vec3, q_ab: Quat) -> tuple[Vec3, Quat]:
    """Invert ``T_a_from_b`` into ``T_b_from_a`` (``q`` must be a unit quaternion)."""
    q_ba = (-q_ab[0], -q_ab[1], -q_ab[2], q_ab[3])
    rx, ry, rz = quat_rotate(q_ba, p_ab)
    return (-rx, -ry, -rz), q_ba


def normalise_quat(q: Quat) -> Quat:
    """Scale ``q`` to unit length (``q`` must not be zero)."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return (x / n, y / n, z / n, w / n)


def canonical_quat(q: Quat) -> Quat:
    """``q`` scaled to unit length, with the sign that makes ``w >= 0`` (``q`` not zero)."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    return (x / n, y / n, z / n, w / n)


def interpolate_pq(p0: Vec3, q0: Quat, p1: Vec3, q1: Quat, alpha: float) -> tuple[Vec3, Quat]:
    """Interpolate two transforms: linear in position, slerp (shortest arc) in rotation.

    Args:
        p0: Position at ``alpha = 0`` [m].
        q0: Unit quaternion at ``alpha = 0``.
        p1: Position at ``alpha = 1`` [m].
        q1: Unit quaternion at ``alpha = 1``.
        alpha: Fraction of the way from 0 to 1.

    Returns:
        The interpolated position [m] and unit quaternion (:func:`quat_slerp`).
    """
    p = (
        p0[0] + alpha * (p1[0] - p0[0]),
        p0[1] + alpha * (p1[1] - p0[1]),
        p0[2] + alpha * (p1[2] - p0[2]),
    )
    return p, quat_slerp(q0, q1, alpha)

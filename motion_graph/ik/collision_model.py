"""The IK's collision bodies and the pairs that can touch, built once from the URDF.

Pinocchio reads the URDF's ``<collision>`` geometry (a ``GeometryModel``, with coal shapes);
each body becomes what the step's kernels measure (:mod:`motion_graph.ik.collision`):

- a sphere is a capsule of length 0, a cylinder or capsule the capsule of its radius and
  length (it contains the cylinder: the caps add the radius at each end);
- a box stays a box (its frame turned so its longest side is z); where two boxes meet, the
  smaller becomes its bounding capsule (along its longest side, radius the half diagonal of
  the other two), as no box-box distance is computed;
- any other shape (a mesh) is its local bounding box.

Pairs, computed once from the model: every two bodies, except bodies of one link or of
links that never move relative to each other (the same joints move both: the legs and the
pelvis), and links joined by one joint: a link and the first link with collision geometry
up its chain of links (through geometry-free links, so a three-hinge shoulder joins the
upper arm to the torso), the rule the MuJoCo body uses (``joint_neighbour_filter``). Such
neighbours always touch near their joint. Then pairs that never come near are dropped:
those whose distance over :data:`PRUNE_SAMPLES` seeded random postures within the joint
limits stays above the influence distance plus :data:`PRUNE_SLACK_M` (a hand never reaches
the feet). The result is kept per robot (URDF text and mount) for the process.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from motion_graph.geometry import FloatArray
from motion_graph.ik.collision import (
    CAP_BOX,
    CAP_CAP,
    G_BOUND,
    G_BOX,
    G_HALF,
    G_OFF,
    G_RAD,
    N_GEO,
    pair_rows,
)
from motion_graph.ik.forward import joint_poses, joint_table
from motion_graph.ik.layout import N_PAR, P_INFLUENCE, IntArray
from motion_graph.robot.model import RobotModel

PRUNE_SAMPLES = 1500
"""Random postures the pair pruning looks at."""
PRUNE_SLACK_M = 0.1
"""A pair is kept when it came within the influence distance plus this [m] in a sample."""

_CACHE: dict[tuple[object, ...], CollisionModel] = {}


@dataclass(frozen=True)
class CollisionModel:
    """Collision bodies and pairs of a robot (see the module docstring).

    Attributes:
        links: The link of each body.
        joints: Per body, the Pinocchio joint its offset is relative to (0, the world, for
            bodies of the fixed base, whose offset is their world pose).
        geo: The body table (bodies, ``N_GEO``): offset, capsule radius and half-length,
            box half extents (zero for capsules), bounding radius [m].
        support: Per body, 1.0 for the joints that move it (bodies, n).
        pairs: The pair table (pairs, 3): body A, body B, mode (A is always the capsule).
        pair_links: The links of each pair.
    """

    links: tuple[str, ...]
    joints: IntArray
    geo: FloatArray
    support: FloatArray
    pairs: IntArray
    pair_links: tuple[tuple[str, str], ...]

    @property
    def n_pairs(self) -> int:
        """Number of pairs."""
        return int(self.pairs.shape[0])


def empty_collision_model(nv: int) -> CollisionModel:
    """No bodies, no pairs (a robot without collision geometry, or avoidance off)."""
    return CollisionModel(
        (), np.zeros(0, dtype=np.int64), np.zeros((0, N_GEO)), np.zeros((0, nv)),
        np.zeros((0, 3), dtype=np.int64), (),
    )  # fmt: skip


def _support(model: pin.Model, joint: int) -> FloatArray:
    mask = np.zeros(model.nv)
    for jid in model.supports[joint]:
        if jid > 0:
            j = model.joints[jid]
            mask[j.idx_v : j.idx_v + j.nv] = 1.0
    return mask


def _shape(geom: object) -> tuple[str, FloatArray, FloatArray]:
    """``(kind, size, offset)`` of a coal shape.

    'capsule' (r, half-length) or 'box' (half extents), and the shape's own offset in its
    geometry frame (4, 4).
    """
    name = type(geom).__name__
    off = np.eye(4)
    if name == "Sphere":
        return "capsule", np.array([float(geom.radius), 0.0]), off  # type: ignore[attr-defined]
    if name in ("Cylinder", "Capsule"):
        r, h = float(geom.radius), float(geom.halfLength)  # type: ignore[attr-defined]
        return "capsule", np.array([r, h]), off
    if name == "Box":
        return "box", np.array(geom.halfSide, dtype=np.float64), off  # type: ignore[attr-defined]
    geom.computeLocalAABB()  # type: ignore[attr-defined]
    box = geom.aabb_local  # type: ignore[attr-defined]
    lo, hi = np.array(box.min_), np.array(box.max_)
    off[:3, 3] = 0.5 * (lo + hi)
    return "box", 0.5 * (hi - lo), off


def _long_axis_z(half: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A rotation (4, 4) putting the longest half extent on z, and the permuted extents."""
    k = int(np.argmax(half))
    order = [(k + 1) % 3, (k + 2) % 3, k]  # a cyclic permutation: a proper rotation
    rot = np.eye(4)
    rot[:3, :3] = np.eye(3)[:, order]
    return rot, half[order]


def _neighbour_link(model: pin.Model, frame: int, with_geometry: set[int]) -> int:
    """The first ancestor link frame (BODY) of ``frame`` that has collision geometry, or -1."""
    f = int(model.frames[frame].parentFrame)
    while f > 0:
        fr = model.frames[f]
        if fr.type == pin.FrameType.BODY and f in with_geometry:
            return f
        f = int(fr.parentFrame)
    return 0 if 0 in with_geometry else -1


def build_collision_model(
    robot: RobotModel,
    influence_m: float = 0.06,
    exclude: tuple[tuple[str, str], ...] = (),
) -> CollisionModel:
    """The collision bodies and pairs of ``robot`` (from its URDF's collision geometry).

    Args:
        robot: The robot (built from a URDF; otherwise it has no collision bodies).
        influence_m: The influence distance the pairs are pruned for [m].
        exclude: Further link pairs never to check.

    Returns:
        The model; empty when the robot has no URDF text or no collision geometry.
    """
    key = (robot.urdf_xml, robot.base_position.tobytes(), robot.base_rotation.tobytes(),
           influence_m, exclude)
    cached = _CACHE.get(key)
    if cached is None:
        cached = _CACHE[key] = _prune(robot, _build(robot, exclude), influence_m)
    return cached


def _prune(robot: RobotModel, cm: CollisionModel, influence_m: float) -> CollisionModel:
    """``cm`` without the pairs that stay far apart over seeded random postures."""
    if not cm.n_pairs:
        return cm
    table = joint_table(robot.model)
    nv = robot.model.nv
    par = np.zeros(N_PAR)
    par[P_INFLUENCE] = influence_m + PRUNE_SLACK_M
    jac = np.zeros((6, nv), order="F")  # as Pinocchio's data.J: the step's compiled variant
    p = cm.n_pairs
    jc, bc = np.empty((p, nv)), np.empty(p)
    cand, dist = np.empty(p, dtype=np.int64), np.empty(p)
    closest = np.full(p, np.inf)
    joint_h = np.tile(np.eye(4), (robot.model.njoints, 1, 1))
    rng = np.random.default_rng(20191)
    for i in range(PRUNE_SAMPLES):
        q = robot.neutral if i == 0 else robot.random_q(rng)
        joint_poses(q, table.parent, table.kind, table.axis, table.iq, table.place, joint_h)
        pair_rows(joint_h, jac, cm.joints, cm.geo, cm.support, cm.pairs, par, jc, bc, cand, dist)
        np.minimum(closest, dist, out=closest)
    keep = closest < influence_m + PRUNE_SLACK_M
    return CollisionModel(
        cm.links, cm.joints, cm.geo, cm.support, cm.pairs[keep],
        tuple(n for n, k in zip(cm.pair_links, keep.tolist(), strict=True) if k),
    )  # fmt: skip


def _build(robot: RobotModel, exclude: tuple[tuple[str, str], ...]) -> CollisionModel:
    """The bodies and every pair that is not excluded (see the module docstring)."""
    model = robot.model
    if robot.urdf_xml is None:
        return empty_collision_model(model.nv)
    gm = pin.buildGeomFromUrdfString(model, robot.urdf_xml, pin.COLLISION)
    objs = list(gm.geometryObjects)
    if not objs:
        return empty_collision_model(model.nv)
    links: list[str] = []
    joints: list[int] = []
    kinds: list[str] = []
    sizes: list[FloatArray] = []
    offsets: list[FloatArray] = []
    supports: list[FloatArray] = []
    link_frames: list[int] = []
    for g in objs:
        joint = int(g.parentJoint)
        kind, size, shape_off = _shape(g.geometry)
        j_m_g = g.placement.homogeneous.dot(shape_off)  # joint -> body
        if kind == "box":
            rot, size = _long_axis_z(size)
            j_m_g = j_m_g.dot(rot)
        links.append(str(model.frames[g.parentFrame].name))
        link_frames.append(int(g.parentFrame))
        joints.append(joint)
        kinds.append(kind)
        sizes.append(size)
        offsets.append(j_m_g)
        supports.append(_support(model, joint))
    ng = len(objs)
    geo = np.zeros((ng, N_GEO))
    for i in range(ng):
        geo[i, G_OFF : G_OFF + 16] = offsets[i].ravel()
        s = sizes[i]
        if kinds[i] == "capsule":
            geo[i, G_RAD], geo[i, G_HALF] = s[0], s[1]
            geo[i, G_BOUND] = s[0] + s[1]
        else:  # the box, and its bounding capsule along z (used against another box)
            geo[i, G_BOX : G_BOX + 3] = s
            geo[i, G_RAD], geo[i, G_HALF] = float(np.hypot(s[0], s[1])), s[2]
            geo[i, G_BOUND] = float(np.linalg.norm(s))
    with_geometry = set(link_frames)
    neighbour = {f: _neighbour_link(model, f, with_geometry) for f in with_geometry}
    skip = {frozenset(p) for p in exclude}
    pairs: list[tuple[int, int, int]] = []
    names: list[tuple[str, str]] = []
    for a in range(ng):
        for b in range(a + 1, ng):
            fa, fb = link_frames[a], link_frames[b]
            if fa == fb or np.array_equal(supports[a], supports[b]):
                continue  # one link, or links that never move relative to each other
            if neighbour[fa] == fb or neighbour[fb] == fa:
                continue
            if frozenset((links[a], links[b])) in skip:
                continue
            ka, kb = kinds[a], kinds[b]
            if ka == "capsule" and kb == "capsule":
                pairs.append((a, b, CAP_CAP))
            elif ka == "capsule":
                pairs.append((a, b, CAP_BOX))
            elif kb == "capsule":
                pairs.append((b, a, CAP_BOX))
            else:  # two boxes: the smaller as its capsule
                small_a = float(np.prod(sizes[a])) <= float(np.prod(sizes[b]))
                pairs.append((a, b, CAP_BOX) if small_a else (b, a, CAP_BOX))
            names.append((links[pairs[-1][0]], links[pairs[-1][1]]))
    return CollisionModel(
        tuple(links),
        np.array(joints, dtype=np.int64),
        geo,
        np.array(supports).reshape(ng, model.nv),
        np.array(pairs, dtype=np.int64).reshape(-1, 3),
        tuple(names),
    )

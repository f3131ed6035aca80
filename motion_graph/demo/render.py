"""Offscreen pictures of the simulated character: frames and a contact sheet of a behaviour.

Rendering needs an OpenGL context without a window: EGL (Mesa's ``libegl1`` +
``libegl-mesa0``, software rendering on a machine without a GPU) or OSMesa
(``libosmesa6``). The backend is ``MUJOCO_GL`` (``egl`` or ``osmesa``; default ``egl``),
chosen here rather than when ``mujoco`` is imported, so importing the MuJoCo body first does
not matter.

Example::

    from motion_graph.demo.render import render_contact_sheet
    render_contact_sheet("out/wave.png", "wave", duration_s=8.0, frames=12)
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from motion_graph.bodies.mujoco_body import MujocoBody
from motion_graph.errors import MotionGraphError
from motion_graph.geometry import FloatArray

BASE = (0.0, 0.0, 0.95)
"""World position of the character's pelvis [m], as the URDF and the MuJoCo config say."""

PERSON_RGBA = (0.95, 0.55, 0.2, 1.0)

ImageArray = NDArray[np.uint8]


class RenderError(MotionGraphError):
    """Offscreen rendering is not available (no EGL/OSMesa) or was asked for wrongly."""


def _gl_context(width: int, height: int) -> Any:
    backend = os.environ.get("MUJOCO_GL", "egl").strip().lower()
    try:
        if backend == "egl":
            # the GL backend MUJOCO_GL asks for, loaded only to render
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext  # type: ignore[no-redef]
        else:
            raise RenderError(f"MUJOCO_GL={backend!r}: offscreen rendering needs 'egl' or 'osmesa'")
        ctx = GLContext(width, height)
        ctx.make_current()
    except RenderError:
        raise
    except Exception as exc:  # ImportError, EGL errors: all mean "no offscreen OpenGL"
        raise RenderError(
            f"cannot create an offscreen OpenGL context with MUJOCO_GL={backend!r}: {exc}. "
            "EGL needs the Debian packages libegl1 and libegl-mesa0; OSMesa needs libosmesa6."
        ) from exc
    return ctx


class FrameRenderer:
    """Renders postures of a :class:`MujocoBody` from a free camera, offscreen.

    Args:
        body: The body (its model and data are used; rendering moves its posture).
        width: Image width [px].
        height: Image height [px].
        lookat: Point the camera looks at [m], world frame.
        distance_m: Camera distance from ``lookat`` [m].
        azimuth_deg: Camera azimuth [deg] (MuJoCo's free camera convention).
        elevation_deg: Camera elevation [deg] (negative: looking down).

    Raises:
        RenderError: No offscreen OpenGL, or an image larger than the offscreen buffer.
    """

    def __init__(
        self,
        body: MujocoBody,
        width: int = 400,
        height: int = 480,
        *,
        lookat: Sequence[float] = (0.5, 0.0, 1.1),
        distance_m: float = 3.4,
        azimuth_deg: float = -115.0,
        elevation_deg: float = -12.0,
    ) -> None:
        model = body.model
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise RenderError(
                f"image {width}x{height} larger than the offscreen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}"
            )
        self.body = body
        self.width, self.height = width, height
        self._ctx = _gl_context(width, height)
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.lookat[:] = lookat
        self._camera.distance = distance_m
        self._camera.azimuth = azimuth_deg
        self._camera.elevation = elevation_deg
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._rect = mujoco.MjrRect(0, 0, width, height)

    def render(
        self,
        q: FloatArray,
        label: str = "",
        person: Mapping[str, FloatArray] | None = None,
    ) -> ImageArray:
        """Render posture ``q`` [rad] (in the body's joint order).

        Args:
            q: Joint positions [rad].
            label: Text drawn in the top-left corner.
            person: Person part positions [m] by name (``head``, ``body``, ``r_wrist``);
                drawn as simple orange shapes. Parts with NaN are skipped.

        Returns:
            The image, shape (height, width, 3), uint8 RGB.
        """
        self._ctx.make_current()
        body = self.body
        body.set_posture_kinematic(q)
        mujoco.mjv_updateScene(
            body.model,
            body.data,
            self._option,
            None,
            self._camera,
            int(mujoco.mjtCatBit.mjCAT_ALL),
            self._scene,
        )
        if person:
            self._add_person(person)
        mujoco.mjr_render(self._rect, self._scene, self._con)
        if label:
            mujoco.mjr_overlay(
                mujoco.mjtFont.mjFONT_NORMAL,
                mujoco.mjtGridPos.mjGRID_TOPLEFT,
                self._rect,
                label,
                None,
                self._con,
            )
        rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, self._rect, self._con)
        return np.ascontiguousarray(np.flipud(rgb))

    def _new_geom(self) -> Any:
        scene = self._scene
        if scene.ngeom >= scene.maxgeom:
            return None
        g = scene.geoms[scene.ngeom]
        scene.ngeom += 1
        return g

    def _add_person(self, person: Mapping[str, FloatArray]) -> None:
        rgba = np.array(PERSON_RGBA, dtype=np.float32)

        def ok(name: str) -> FloatArray | None:
            p = person.get(name)
            if p is None or not np.all(np.isfinite(p)):
                return None
            return np.asarray(p, dtype=np.float64)

        head, chest, wrist = ok("head"), ok("body"), ok("r_wrist")
        if head is not None and (g := self._new_geom()) is not None:
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([0.1, 0, 0]),
                head,
                np.eye(3).ravel(),
                rgba,
            )
        if chest is not None and (g := self._new_geom()) is not None:
            mujoco.mjv_initGeom(
                g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba
            )
            low = np.array([chest[0], chest[1], 0.1])
            mujoco.mjv_connector(
                g, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.13, low, chest + np.array([0.0, 0.0, 0.25])
            )
        if chest is not None and wrist is not None and (g := self._new_geom()) is not None:
            mujoco.mjv_initGeom(
                g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba
            )
            shoulder = chest + np.array([0.0, 0.0, 0.3])
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.035, shoulder, wrist)

    def close(self) -> None:
        """Free the OpenGL resources."""
        self._con.free()
        self._ctx.free()


def render_contact_sheet(
    path: str | Path,
    behavior: str = "wave",
    *,
    duration_s: float = 8.0,
    frames: int = 12,
    columns: int = 4,
    width: int = 320,
    height: int = 400,
    person: Any = None,
    params: Mapping[str, float] | None = None,
    start_s: float = 1.0,
    character: str = "hinge",
) -> Path:
    """Run a behaviour on the MuJoCo body and save a grid of snapshots as a PNG.

    The run is the runner's lockstep loop (200 Hz control, 1 ms physics); the snapshots show
    the measured (simulated) posture at ``frames`` evenly spaced times from ``start_s`` to
    the end, labelled with time and state, and the scripted person in orange.

    Args:
        path: PNG file to write (folders are created).
        behavior: Shipped behaviour name or a behaviour file.
        duration_s: Simulated time to run [s].
        frames: Number of snapshots.
        columns: Snapshots per row.
        width: Snapshot width [px].
        height: Snapshot height [px].
        person: A :class:`~motion_graph.sim.person.ScriptedPerson`; default: the demo person.
        params: Behaviour parameter values.
        start_s: Time of the first snapshot [s].
        character: The package's character: ``hinge`` or ``ball`` (ball joints, PD on SO(3)).

    Returns:
        The path written.

    Raises:
        RenderError: Offscreen rendering is not available here.
    """
    # matplotlib is heavy: loaded only to plot
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from motion_graph.demo.runner import run_behavior
    from motion_graph.resources import behavior_file, character_part_map, character_urdf
    from motion_graph.robot import PartMap, RobotModel
    from motion_graph.sim.person import demo_person

    robot = RobotModel.from_urdf(character_urdf(character), base_position=BASE)
    part_map = PartMap.load(character_part_map(character), robot)
    body = MujocoBody.for_character(character=character)
    renderer = FrameRenderer(body, width, height)  # fail early, before the run
    try:
        log = run_behavior(
            behavior_file(behavior),
            person=demo_person() if person is None else person,
            duration_s=duration_s,
            body=body,
            robot=robot,
            part_map=part_map,
            params=params,
        )
        times = np.linspace(start_s, log.t[-1], frames)
        idx = [int(np.argmin(np.abs(log.t - t))) for t in times]
        images = [
            renderer.render(
                log.q_meas[i],
                label=f"t = {log.t[i]:.2f} s  {log.states[i]}",
                person={k: v[i] for k, v in log.person.items()},
            )
            for i in idx
        ]
    finally:
        renderer.close()
        body.close()
    rows = -(-frames // columns)
    fig, axes = plt.subplots(
        rows, columns, figsize=(columns * width / 100, rows * height / 100), dpi=100
    )
    for k, ax in enumerate(np.atleast_1d(axes).ravel()):
        ax.axis("off")
        if k < len(images):
            ax.imshow(images[k])
    joints = "ball joints: PD on SO(3)" if robot.layout.has_balls else "PD joints"
    fig.suptitle(f"{log.behavior} on the MuJoCo body of the {character} character ({joints}, "
                 "1 ms physics)")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out

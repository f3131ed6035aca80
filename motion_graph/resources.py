"""Where the package's data lives: ``config/``, ``urdf/``, ``launch/``.

In a source checkout (pip editable install) they sit next to the ``motion_graph`` package; in
an install (``pip install .``, colcon) they are in ``<prefix>/share/motion_graph``, found
through the ament index (``AMENT_PREFIX_PATH``) as ROS 2's tools find them, else through the
installed distribution's file list (a pip install outside any ROS environment). The
executables of an install are in ``<prefix>/lib/motion_graph`` (docs/nodes.md, "Install
layouts").
"""

from __future__ import annotations

import functools
import shutil
from dataclasses import dataclass
from pathlib import Path

from motion_graph.errors import MotionGraphError, NameNotFoundError

PACKAGE = "motion_graph"


@functools.cache
def share_dir() -> Path:
    """Return the folder holding ``config/``, ``urdf/`` and ``launch/``.

    Raises:
        MotionGraphError: Neither a source checkout nor an ament install was found.
    """
    checkout = source_checkout()
    if checkout is not None:
        return checkout
    try:
        from ament_index_python.packages import get_package_share_directory  # optional (ament)

        return Path(get_package_share_directory(PACKAGE))
    except Exception as exc:  # ament_index raises its own types, or is absent
        installed = _recorded_share_dir()
        if installed is not None:
            return installed
        raise MotionGraphError(
            f"cannot find the {PACKAGE} data folder: not a source checkout "
            f"({Path(__file__).resolve().parent.parent}), the ament index has no {PACKAGE} "
            f"({exc}) and the installed distribution lists no share/{PACKAGE}/package.xml"
        ) from exc


def source_checkout() -> Path | None:
    """The source tree this module runs from (an editable install), or None when installed."""
    checkout = Path(__file__).resolve().parent.parent
    if (checkout / "package.xml").is_file() and (checkout / "config").is_dir():
        return checkout
    return None


def _recorded_share_dir() -> Path | None:
    """``<prefix>/share/motion_graph`` of the installed distribution, from its file list."""
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        dist = distribution(PACKAGE)
    except PackageNotFoundError:
        return None
    for f in dist.files or ():
        if f.as_posix().endswith(f"share/{PACKAGE}/package.xml"):
            path = Path(str(dist.locate_file(f))).resolve()
            if path.is_file():
                return path.parent
    return None


def installed_executable(name: str) -> Path | None:
    """``<prefix>/lib/motion_graph/<name>`` of an install, found as launch_ros finds it.

    launch_ros's ``ExecutableInPackage`` takes the package's prefix from the ament index and
    looks for an executable file ``name`` in ``<prefix>/lib/<package>``; the prefix here is
    the one holding :func:`share_dir`.

    Returns:
        The path; None in a source checkout (run the module instead) or when it is missing.
    """
    if source_checkout() is not None:
        return None
    found = shutil.which(name, path=str(share_dir().parent.parent / "lib" / PACKAGE))
    return Path(found) if found else None


def resource(*parts: str) -> Path:
    """Return the path of a packaged file, e.g. ``resource("urdf", "character.urdf")``."""
    return share_dir().joinpath(*parts)


@dataclass(frozen=True)
class CharacterFiles:
    """The files of one of the package's characters.

    Attributes:
        name: The character's name (:data:`CHARACTERS`).
        urdf: Its URDF (the robot model; a ball joint as its twin, docs/design.md).
        part_map: Its part map.
        mujoco_config: The MuJoCo body's config (gains, physics).
    """

    name: str
    urdf: Path
    part_map: Path
    mujoco_config: Path


_CHARACTERS = {
    "hinge": ("character.urdf", "character.yaml", "mujoco_body.yaml"),
    "ball": ("ball_character.urdf", "ball_character.yaml", "mujoco_body_ball.yaml"),
}
CHARACTERS = tuple(_CHARACTERS)
"""The package's characters: ``hinge`` (one-angle joints only, urdf/character.urdf) and
``ball`` (ball-jointed shoulders, wrists, waist and neck, urdf/ball_character.urdf)."""

DEFAULT_CHARACTER = "hinge"
"""The character everything uses unless told otherwise."""


def character_files(name: str = DEFAULT_CHARACTER) -> CharacterFiles:
    """The files of a shipped character.

    Raises:
        NameNotFoundError: Not one of :data:`CHARACTERS` (the message lists them).
    """
    if name not in _CHARACTERS:
        raise NameNotFoundError("character", name, CHARACTERS)
    urdf, part_map, mujoco_config = _CHARACTERS[name]
    return CharacterFiles(
        name, resource("urdf", urdf), resource("config", "part_maps", part_map),
        resource("config", mujoco_config),
    )  # fmt: skip


def character_urdf(name: str = DEFAULT_CHARACTER) -> Path:
    """A shipped character's URDF (default: the hinge character's)."""
    return character_files(name).urdf


def character_part_map(name: str = DEFAULT_CHARACTER) -> Path:
    """A shipped character's part map (default: the hinge character's)."""
    return character_files(name).part_map


def behavior_file(name: str) -> Path:
    """A shipped behaviour by name (``"wave"``) or the path given, if it exists as given."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    return resource("config", "behaviors", f"{name}.yaml")

"""Fixtures shared by the test modules: the package's character (robot model, part map).

A module that needs another robot defines its own ``robot`` fixture, which takes precedence.
"""

from __future__ import annotations

import os
from pathlib import Path

# The kernel tests inspect numba's just-in-time dispatcher, so this process runs it even where
# the ahead-of-time build exists (test_ik_aot.py compares the two); set MOTION_GRAPH_KERNEL to
# choose otherwise. motion_graph/jit.py decides once, when first imported; the nodes the tests
# start get the environment as it was, so they run as a user's do (the build when present).
if "MOTION_GRAPH_KERNEL" not in os.environ:
    os.environ["MOTION_GRAPH_KERNEL"] = "jit"
    import motion_graph.jit  # noqa: F401  (decides now)

    del os.environ["MOTION_GRAPH_KERNEL"]

import pytest

from motion_graph.robot import PartMap, RobotModel

ROOT = Path(__file__).resolve().parents[1]
CHARACTER_URDF = ROOT / "urdf" / "character.urdf"
CHARACTER_PART_MAP = ROOT / "config" / "part_maps" / "character.yaml"
CHARACTER_BASE_M = (0.0, 0.0, 0.95)
"""Where the character's pelvis stands in the world [m] (its part map's mount)."""


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    """The character, its base at :data:`CHARACTER_BASE_M`."""
    return RobotModel.from_urdf(CHARACTER_URDF, base_position=CHARACTER_BASE_M)


@pytest.fixture(scope="module")
def part_map(robot: RobotModel) -> PartMap:
    """The character's part map."""
    return PartMap.load(CHARACTER_PART_MAP, robot)

"""The scaling and pink benchmark helpers: generated humanoids, trial loop, pink fallback."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motion_graph.behavior import load_behavior
from motion_graph.bench import core, models, pink_compare, scale
from motion_graph.engine import MotionEngine
from motion_graph.errors import MotionGraphError
from motion_graph.resources import resource
from motion_graph.robot import load_robot


@pytest.mark.parametrize("dof", sorted(models.SIZES))
def test_generated_humanoid_has_the_dof_and_keeps_the_character_frames(
    dof: int, tmp_path: Path
) -> None:
    robot, part_map = models.load_humanoid(dof, tmp_path)
    assert robot.nq == dof
    (tmp_path / "base").mkdir()
    base, base_map = models.load_humanoid(18, tmp_path / "base")
    # The character's joints are all there; the extra chains do not move its frames.
    assert set(base.joint_names) <= set(robot.joint_names)
    engine = MotionEngine(load_behavior(core.THREE_PARTS), robot, part_map)
    engine.reset()
    ref = MotionEngine(load_behavior(core.THREE_PARTS), base, base_map)
    ref.reset()
    for name in ("right_hand", "left_hand", "torso"):
        np.testing.assert_allclose(
            engine.inputs.parts[name].p, ref.inputs.parts[name].p, atol=1e-12
        )
    q, _ = engine.tick(0.005, 0.005)
    assert q.shape == (dof,) and np.all(np.isfinite(q))


def test_unknown_size_lists_the_sizes() -> None:
    with pytest.raises(MotionGraphError, match="48"):
        models.humanoid_urdf(47)


def test_shipped_48dof_model_matches_the_generator() -> None:
    urdf = resource("urdf", "humanoid_48dof.urdf")
    part_map = resource("config", "part_maps", "humanoid_48dof.yaml")
    assert urdf.read_text(encoding="utf-8") == models.humanoid_urdf(48)
    robot, _ = load_robot(urdf, part_map)
    assert robot.nq == 48


def test_missed_fraction_is_a_fraction() -> None:
    f = scale.missed_fraction(1, duration_s=0.05)
    assert 0.0 <= f <= 1.0


def test_pink_benchmark_reports_instead_of_failing_without_pink(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(pink_compare, "pink_missing", lambda: "No module named 'pink'")
    out = pink_compare.pink_results(quick=True)
    assert out == {"pink_available": False, "pink_unavailable_reason": "No module named 'pink'"}


def test_tick_profile_writes_the_call_tree_and_splits_the_tick(tmp_path: Path) -> None:
    from motion_graph.bench.profile import profile_tick

    shares = profile_tick(tmp_path, n_ticks=400)
    assert (tmp_path / "tick.html").stat().st_size > 0
    text = (tmp_path / "tick.txt").read_text(encoding="utf-8")
    assert "MotionEngine.tick" in text
    names = [name for name, _ in shares]
    # The tick's parts, each sampled; children of one frame split its time exactly.
    for part in ("update_position", "evaluate (graph.py)", "_refresh_own_parts", "step"):
        assert any(n.startswith(part) for n in names), names
    assert sum(share for _, share in shares) == pytest.approx(1.0, abs=1e-9)


def test_work_percentile_grows_with_the_characters() -> None:
    one = scale.work_p99_s(1, duration_s=0.3)
    four = scale.work_p99_s(4, duration_s=0.3)
    assert 0.0 < one < four

"""The hand-over on the servo humanoid: launch/servo.launch.yaml on an emulated DYNAMIXEL bus.

``motion-graph launch servo.launch.yaml behavior:=handover people:=['1:left', '2:right']``
with the bus emulator: an agent (this test) chooses person 2 and holds their wrist where the
small robot's right hand reaches; the robot waves, reaches, emits ``released`` and returns,
with the servos commanded through the real dynamixel-sdk. The servo config is the shipped
one with a patient latency timer and Bus Watchdog (as in test_ros_dynamixel_node.py), so a
loaded test machine does not turn late replies into failures.
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("dynamixel_sdk")
pytest.importorskip("hri_msgs.msg")

from _ros_helpers import REPO, log_text, spawn, stop

from motion_graph.bodies.dynamixel import load_servo_config
from motion_graph.testing.dxl_emulator import DxlEmulator

pytestmark = pytest.mark.ros

WRIST = np.array([0.18, -0.12, 0.05])
"""Where person 2 holds their wrist: within the servo humanoid's right-arm reach [m]."""


@pytest.fixture
def emu(tmp_path: Path) -> Iterator[tuple[DxlEmulator, Path]]:
    text = (REPO / "config" / "servos" / "servo_humanoid.yaml").read_text(encoding="utf-8")
    slow, n = re.subn(r"latency_timer_ms: 1\b", "latency_timer_ms: 50", text)
    slow, m = re.subn(r"watchdog_ms: 100\b", "watchdog_ms: 500", slow)
    assert n == m == 1
    path = tmp_path / "servo_humanoid.yaml"
    path.write_text(slow, encoding="utf-8")
    with DxlEmulator.from_config(load_servo_config(path)) as e:
        yield e, path


def test_the_servo_humanoid_hands_over_to_the_chosen_person(emu, tmp_path: Path) -> None:
    from motion_graph.ros.observer import Observer

    bus, config = emu
    log = tmp_path / "launch.log"
    proc = spawn(["-m", "motion_graph.cli", "launch", "launch/servo.launch.yaml",
                  f"port:={bus.port}", f"servo_config:={config}", "behavior:=handover",
                  "people:=['1:left', '2:right']", "--sigint-timeout", "5"], log)
    obs = Observer("handover_servo_test", tf=False, joint_states=False)
    try:
        assert obs.wait_until(lambda: obs.state == "idle", 60.0), log_text(log)
        deadline = time.monotonic() + 20.0
        while True:  # the motion node answers once it is configured
            try:
                obs.set_parameters_or_raise("/motion_graph", {"chosen_person": "2"})
                break
            except Exception:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        released = False
        end = time.monotonic() + 60.0
        while time.monotonic() < end and not released:
            obs.move_person("r_wrist_2", WRIST)
            released = "released" in obs.emitted
            time.sleep(0.1)
        assert released, f"{[c.state for c in obs.states]}\n{log_text(log)}"
        states = [c.state for c in obs.states]
        assert states.index("wave_out") < states.index("offer") < states.index("release"), states
        assert obs.wait_for_state("done", 10.0), log_text(log)
        with bus.lock:
            writes = {sid: len(bus.servo(sid).goal_writes) for sid in (1, 3, 5)}
        assert all(n > 50 for n in writes.values()), writes  # the right arm was driven
    finally:
        obs.close()
        stop(proc, timeout_s=15.0)
    assert "emitted 'released' (state release)" in log_text(log)

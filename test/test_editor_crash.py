"""The editor server SIGKILLed mid-save, run the way users run it, without a browser.

``motion-graph editor --no-ros`` is started as a subprocess on a copy of a behaviour folder.
A client thread saves large (~0.9 MB) behaviour files over the HTTP API one after the other,
each a different valid version, and the test SIGKILLs the server's process group at a seeded
random moment: half of the kills at any point of the save loop, half just after the save's
temporary file appears (a random 0-4 ms later: inside the write / fsync / rename). After each
kill the file on disk must be the last acknowledged version or the one in flight, byte for
byte (never a part of one, never empty), and must load as a behaviour; on restart the
editor removes the temporary file the kill left and serves the file again. There are
20 kills, or more (up to 80) until one of the aimed ones has hit a write.

A second test races several clients' saves against one ``base_hash``: exactly one wins.

SIGKILL stops the process, not the machine: what reached the page cache survives it, so
this checks the write-then-rename protocol, not the fsync ordering a power cut needs.
"""

from __future__ import annotations

import contextlib
import hashlib
import http.client
import json
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

from motion_graph.behavior import load_behavior
from motion_graph.resources import character_part_map, resource
from motion_graph.robot import read_part_names

REPO = Path(__file__).resolve().parents[1]
NAME = "wave.yaml"
SEED = 20260813
KILLS = 20
MAX_KILLS = 80
PAD_LINES = 8800  # ~0.9 MB of comment: under the 1 MiB a behaviour file may have
WRITE_WINDOW_S = 0.004  # a 0.9 MB write + fsync + rename takes ~3 ms on this ext4
_SERVING = re.compile(r"editor: serving http://127\.0\.0\.1:(\d+)/")
_TEMP = re.compile(r"^\.wave\.yaml\.[A-Za-z0-9_]+\.tmp$")


def _version(k: int) -> bytes:
    """Valid behaviour file number ``k``: wave.yaml, another mood default, ~0.9 MB of comment.

    Every line of the padding names ``k``, so a mix of two versions cannot equal either.
    """
    text = (resource("config", "behaviors") / NAME).read_text()
    text = text.replace("    default: 0.5\n", f"    default: {(k % 100) / 100:.2f}\n", 1)
    assert f"default: {(k % 100) / 100:.2f}" in text
    pad = "".join(f"# version {k:06d} line {j:05d} {'.' * 72}\n" for j in range(PAD_LINES))
    return (text + pad).encode()


class Editor:
    """``motion-graph editor --no-ros --port 0`` on ``folder``, in its own process group."""

    def __init__(self, folder: Path, log: Path) -> None:
        self.log = log
        with log.open("ab") as fh:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "motion_graph.cli", "editor", "--no-ros", "--port", "0",
                 "--behaviors-dir", str(folder), "--log-level", "warning"],
                stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=REPO,
                env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True)
        self.port = self._wait_port(30.0)

    def _wait_port(self, timeout_s: float) -> int:
        start = self.log.stat().st_size if self.log.exists() else 0
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = _SERVING.search(self.log.read_bytes()[start:].decode(errors="replace"))
            if m:
                return int(m.group(1))
            assert self.proc.poll() is None, f"editor exited\n{self.log.read_text()}"
            time.sleep(0.02)
        raise AssertionError(f"editor did not start\n{self.log.read_text()}")

    def request(self, method: str, path: str, body: Any = None,
                timeout_s: float = 30.0) -> tuple[int, Any]:
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout_s)
        try:
            data = None if body is None else json.dumps(body).encode()
            conn.request(method, path, body=data, headers={"Content-Type": "application/json"})
            resp = conn.getresponse()
            return resp.status, json.loads(resp.read())
        finally:
            conn.close()

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> int:
        """SIGINT, as a user's Ctrl-C; the exit code."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGINT)
        try:
            return self.proc.wait(10)
        finally:
            self.kill()


class Saver(threading.Thread):
    """Saves version after version until the server goes away; remembers what was acked."""

    def __init__(self, editor: Editor, first: int, acked: bytes) -> None:
        super().__init__(daemon=True)
        self.editor = editor
        self.k = first
        self.acked = acked
        self.in_flight: bytes | None = None
        self.unexpected: list[tuple[int, Any]] = []
        self.saves = 0

    def run(self) -> None:
        while True:
            data = _version(self.k)
            self.k += 1
            self.in_flight = data
            body = {"text": data.decode(), "base_hash": hashlib.sha256(self.acked).hexdigest()}
            try:
                status, answer = self.editor.request("PUT", f"/api/behaviors/{NAME}", body)
            except (OSError, http.client.HTTPException, ValueError):
                return  # killed (connection refused, reset, or a cut-off answer)
            if status != 200 or answer.get("hash") != hashlib.sha256(data).hexdigest():
                self.unexpected.append((status, answer))
                return
            self.acked, self.in_flight = data, None
            self.saves += 1


def _temps(folder: Path) -> list[str]:
    return sorted(n for n in os.listdir(folder) if _TEMP.match(n))


def _wait_for_temp(folder: Path, saver: Saver, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and saver.is_alive():
        if any(_TEMP.match(n) for n in os.listdir(folder)):
            return True
    return False


def _check_loads(path: Path) -> None:
    load_behavior(path, part_names=set(read_part_names(character_part_map())))


def test_sigkill_mid_save_leaves_a_whole_version(tmp_path: Path) -> None:
    folder = tmp_path / "behaviors"
    folder.mkdir()
    target = folder / NAME
    target.write_bytes((resource("config", "behaviors") / NAME).read_bytes())
    log = tmp_path / "editor.log"
    rng = random.Random(SEED)
    acked = target.read_bytes()
    k = 1
    outcomes: list[str] = []  # per kill: which version the disk held, and what was left over
    stray_total = 0
    editor = Editor(folder, log)
    try:
        i = -1
        # at least KILLS; more (up to MAX_KILLS) until an aimed kill has hit a write: on a
        # slow machine seeing the temporary file and killing can take longer than a write
        while (i := i + 1) < KILLS or (stray_total == 0 and i < MAX_KILLS):
            saver = Saver(editor, k, acked)
            saver.start()
            if i % 2:  # aimed: inside the write of a save
                assert _wait_for_temp(folder, saver, 20.0), (saver.unexpected, log.read_text())
                time.sleep(rng.uniform(0.0, WRITE_WINDOW_S))
            else:  # anywhere in the save loop (parsing, checking, writing, answering)
                time.sleep(rng.uniform(0.0, 0.6))
            editor.kill()
            saver.join(30)
            assert not saver.is_alive()
            assert not saver.unexpected, saver.unexpected
            k = saver.k
            on_disk = target.read_bytes()
            if on_disk == saver.acked:
                held = "acked"
            elif on_disk == saver.in_flight:
                held = "in flight"  # renamed in place, killed before it answered
            else:
                raise AssertionError(
                    f"kill {i}: {len(on_disk)} bytes on disk are neither the last acknowledged "
                    f"version ({len(saver.acked)} bytes) nor the one in flight; starts "
                    f"{on_disk[:60]!r}, ends {on_disk[-60:]!r}")
            _check_loads(target)
            stray = _temps(folder)
            stray_total += len(stray)
            outcomes.append(f"{held}{'+tmp' if stray else ''}")
            acked = on_disk
            # Restart: leftovers removed, the file listed and served as it is on disk.
            editor = Editor(folder, log)
            assert _temps(folder) == [], (stray, os.listdir(folder))
            status, listing = editor.request("GET", "/api/behaviors")
            assert status == 200 and listing["files"] == [NAME], listing
            status, got = editor.request("GET", f"/api/behaviors/{NAME}")
            assert status == 200, got
            assert got["text"].encode() == on_disk and got["problems"] == []
            assert got["hash"] == hashlib.sha256(on_disk).hexdigest()
        code = editor.stop()
    finally:
        editor.kill()
    print(f"{len(outcomes)} kills after {k - 1} saves sent: {outcomes}")
    assert code == 0, log.read_text()
    assert "Traceback" not in log.read_text(), log.read_text()
    # The aimed kills must have hit a save between its temporary file and the rename, or
    # this test did not test the write; each such kill leaves the temporary file.
    assert stray_total >= 1, outcomes
    assert sorted(os.listdir(folder)) == [NAME]


def test_racing_saves_with_one_base_hash_one_wins(tmp_path: Path) -> None:
    """Clients that all read the same version save at once: one 200, the others 409."""
    folder = tmp_path / "behaviors"
    folder.mkdir()
    target = folder / NAME
    target.write_bytes((resource("config", "behaviors") / NAME).read_bytes())
    editor = Editor(folder, tmp_path / "editor.log")
    clients = 4
    try:
        for r in range(5):
            status, got = editor.request("GET", f"/api/behaviors/{NAME}")
            assert status == 200
            base = got["hash"]
            versions = [_version(100 * r + c) for c in range(clients)]
            answers: list[tuple[int, Any] | None] = [None] * clients
            barrier = threading.Barrier(clients)

            def save(c: int, base: str = base, versions: list[bytes] = versions,
                     answers: list[tuple[int, Any] | None] = answers,
                     barrier: threading.Barrier = barrier) -> None:
                body = {"text": versions[c].decode(), "base_hash": base}
                barrier.wait()
                answers[c] = editor.request("PUT", f"/api/behaviors/{NAME}", body)

            threads = [threading.Thread(target=save, args=(c,)) for c in range(clients)]
            for t in threads:
                t.start()
            for t in threads:
                t.join(60)
            assert all(a is not None for a in answers), answers
            statuses = sorted(a[0] for a in answers if a is not None)
            assert statuses == [200] + [409] * (clients - 1), statuses
            winner = next(c for c, a in enumerate(answers) if a is not None and a[0] == 200)
            on_disk = target.read_bytes()
            assert on_disk == versions[winner]
            for a in answers:
                assert a is not None
                if a[0] == 409:  # the loser is told the hash now on disk, to re-read
                    assert a[1]["hash"] == hashlib.sha256(on_disk).hexdigest(), a[1]
            _check_loads(target)
        assert editor.stop() == 0
    finally:
        editor.kill()
    assert sorted(os.listdir(folder)) == [NAME]

"""The config reader (motion_graph.config_yaml): the first problem as file:line ConfigError."""

from __future__ import annotations

from pathlib import Path

import pytest

from motion_graph.config_yaml import parse_config, read_config
from motion_graph.errors import ConfigError

TEXT = """\
version: 1
bus:
  port: /dev/ttyUSB0
  baudrate: 57600
  fast: true
  mode: position
joints:
  a: {id: 1, gain: 2.5, axis: [0, 0, 1]}
"""


def error(text: str) -> ConfigError:
    with pytest.raises(ConfigError) as exc:
        top = parse_config(text, "c.yaml", "servo config", empty="expected version, bus")
        top.check_keys(("version", "bus", "joints"), required=("version", "bus"))
        bus = top.sub("bus")
        bus.check_keys(("port", "baudrate", "fast", "mode"))
        bus.string("port")
        bus.integer("baudrate", minimum=9600, maximum=4_000_000)
        bus.boolean("fast", False)
        bus.choice("mode", ("position", "velocity"), "position", noun="mode")
        joint = top.sub("joints").sub("a")
        joint.number("gain", positive=True)
        joint.vector3("axis")
    return exc.value


def test_a_good_file_reads_and_every_value_has_its_line() -> None:
    top = parse_config(TEXT, "c.yaml", "servo config")
    bus = top.sub("bus")
    assert (bus.string("port"), bus.integer("baudrate"), bus.boolean("fast")) == (
        "/dev/ttyUSB0", 57600, True)  # fmt: skip
    assert bus.integer("timeout_ms", 20) == 20 and bus.key_line("baudrate") == 4
    joint = top.sub("joints").sub("a")
    assert joint.vector3("axis") == (0.0, 0.0, 1.0) and joint.value_line("axis") == 8
    assert top.sub("safety", default_empty=True).boolean("on", True)


@pytest.mark.parametrize(
    ("old", "new", "line", "words"),
    [
        ("version: 1\n", "version: 1\nextra: 2\n", 2, ["unknown key 'extra'", "'joints'"]),
        ("version: 1\n", "", 1, ["missing required key 'version'"]),
        ("57600", "fast", 4, ["whole number", "'fast'"]),
        ("57600", "300", 4, [">= 9600"]),
        ("fast: true", "fast: 1", 5, ["true or false"]),
        ("mode: position", "mode: torque", 6, ["unknown mode 'torque'", "velocity"]),
        ("gain: 2.5", "gain: 0", 8, ["> 0"]),
        ("gain: 2.5", "gain: .inf", 8, ["finite number"]),
        ("axis: [0, 0, 1]", "axis: [0, 1]", 8, ["list of 3 numbers"]),
        ("  mode: position\n", "  mode: position\n  port: x\n", 7, ["duplicate key 'port'"]),
        ("  baudrate: 57600", "  baudrate: [57600", 5, ["invalid YAML"]),
        ("a: {id: 1, gain: 2.5, axis: [0, 0, 1]}", "a: 7", 8, ["joints.a must be a mapping"]),
    ],
)
def test_the_first_problem_is_raised_with_its_line(
    old: str, new: str, line: int, words: list[str]
) -> None:
    assert old in TEXT
    err = error(TEXT.replace(old, new, 1))
    assert (err.file, err.line) == ("c.yaml", line), err
    for word in words:
        assert word in err.message, err


def test_empty_and_unreadable_files(tmp_path: Path) -> None:
    assert "empty servo config; expected version, bus" in error("").message
    assert len(parse_config("", "c.yaml", "servo config")) == 0  # empty allowed: {}
    with pytest.raises(ConfigError, match=r"nothing\.yaml:0: cannot read"):
        read_config(tmp_path / "nothing.yaml", "servo config")
    assert "must be a mapping" in error("- 1\n").message


WORDS = """\
delay_us: keep
fast: auto
gain: 2.5
version: 1
"""


def _read_words(text: str) -> tuple[int | None, bool | None, float, int]:
    """A value that may be a word instead of a number or a boolean, and a fixed set."""
    top = parse_config(text, "w.yaml", "servo config")
    delay = None if top.word("delay_us", ("keep",)) else top.integer(
        "delay_us", 0, minimum=0, or_words=("keep",))  # fmt: skip
    fast = None if top.word("fast", ("auto",)) else top.boolean("fast", or_words=("auto",))
    gain = 1.0 if top.word("gain", ("default",)) else top.number(
        "gain", positive=True, or_words=("default",))  # fmt: skip
    version = top.integer("version", choices=(1, 2), noun="version")
    return delay, fast, gain, version


def test_words_in_place_of_values_and_fixed_sets_of_numbers() -> None:
    assert _read_words(WORDS) == (None, None, 2.5, 1)
    text = WORDS.replace("keep", "20").replace("auto", "false").replace("2.5", "default")
    assert _read_words(text) == (20, False, 1.0, 1)
    top = parse_config("a: 1\n", "w.yaml")
    assert top.word("a", ("keep",)) is None and top.word("absent", ("keep",)) is None


@pytest.mark.parametrize(
    ("old", "new", "line", "words"),
    [
        ("keep", "never", 1, ["delay_us must be a whole number or 'keep', got 'never'"]),
        ("keep", "-2", 1, ["delay_us must be >= 0"]),
        ("auto", "maybe", 2, ["fast must be true, false or 'auto', got 'maybe'"]),
        ("2.5", "[1]", 3, ["gain must be a finite number or 'default', got a list"]),
        ("version: 1", "version: 3", 4, ["version: unsupported version 3; valid: 1, 2"]),
    ],
)
def test_words_and_fixed_sets_name_every_valid_choice(
    old: str, new: str, line: int, words: list[str]
) -> None:
    with pytest.raises(ConfigError) as exc:
        _read_words(WORDS.replace(old, new, 1))
    assert (exc.value.file, exc.value.line) == ("w.yaml", line), exc.value
    for word in words:
        assert word in exc.value.message, exc.value


@pytest.mark.parametrize(
    ("text", "hint"),
    [("1e6", "write 1000000.0"), ("1.0e6", "write 1000000.0"), ("5e-8", "write 5.0e-08")],
)
def test_a_number_yaml_reads_as_text_says_how_to_write_it(text: str, hint: str) -> None:
    # YAML 1.1 (PyYAML) takes an exponent without a dot and a sign for text.
    top = parse_config(f"gain: {text}\n", "w.yaml")
    with pytest.raises(ConfigError) as exc:
        top.number("gain")
    assert exc.value.line == 1 and "must be a finite number" in exc.value.message
    assert hint in exc.value.message, exc.value
    # The suggestion itself reads back as the same number.
    fixed = hint.removeprefix("write ")
    assert parse_config(f"gain: {fixed}\n", "w.yaml").number("gain") == float(text)
    with pytest.raises(ConfigError, match=r"got 'fast'$"):  # no hint for a word
        parse_config("gain: fast\n", "w.yaml").number("gain")

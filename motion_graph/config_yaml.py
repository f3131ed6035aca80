"""Config files (part maps, body and servo configs): strict YAML reading with line numbers.

Built on the package's one YAML reader (:mod:`motion_graph.yaml_lines`), so every config
file gets the same checks (syntax, duplicate keys, tabs, encoding, size and alias limits)
and the same ``file:line`` errors. Where a behaviour file collects every problem, a config
file stops at the first: everything here raises :class:`~motion_graph.errors.ConfigError`.

Typical use::

    top = read_config(path, "servo config", empty="expected keys version, bus, joints")
    top.check_keys(("version", "bus", "joints", "safety"), required=("version", "bus"))
    bus = top.sub("bus")
    baud = bus.integer("baudrate", 57600, minimum=9600)
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path as FilePath

from motion_graph.errors import ConfigError, Problem
from motion_graph.yaml_lines import LineMap, Path, YamlDocument, parse_yaml, read_yaml_file

__all__ = ["ConfigMap", "config_error", "config_map", "parse_config", "read_config"]

_SYNTAX = "YAML syntax error"


def config_error(problem: Problem) -> ConfigError:
    """A YAML reader's problem as a :class:`ConfigError` (syntax errors say "invalid YAML")."""
    message = problem.message
    if message.startswith(_SYNTAX):
        message = "invalid YAML" + message.removeprefix(_SYNTAX)
    return ConfigError(problem.file, problem.line, message)


def config_map(doc: YamlDocument, file: str, what: str, empty: str | None = None) -> ConfigMap:
    """The top-level mapping of a parsed config document.

    Args:
        doc: The document (:func:`~motion_graph.yaml_lines.parse_yaml`).
        file: Its file name, for errors.
        what: What the file is, for errors (e.g. ``"part map"``).
        empty: For an empty document, what was expected (it is an error then); None: an
            empty document is an empty mapping.

    Raises:
        ConfigError: The first problem of the document, or it is empty (with ``empty``) or
            not a mapping.
    """
    if doc.problems:
        raise config_error(doc.problems[0])
    data = doc.data
    if data is None:
        if empty is not None:
            raise ConfigError(file, 1, f"empty {what}; {empty}")
        data = {}
    return ConfigMap(data, doc.lines, file, (), f"the {what}")


def read_config(path: str | FilePath, what: str, empty: str | None = None) -> ConfigMap:
    """Read a config file's top-level mapping (see :func:`config_map`).

    Raises:
        ConfigError: The file is unreadable (line 0), not YAML, or not a mapping.
    """
    file = str(path)
    return config_map(read_yaml_file(file), file, what, empty)


def parse_config(
    text: str | bytes, file: str = "<string>", what: str = "config", empty: str | None = None
) -> ConfigMap:
    """Parse a config given as text (see :func:`config_map`)."""
    return config_map(parse_yaml(text, file), file, what, empty)


def _describe(value: object) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return repr(value)


def _names(options: Sequence[str]) -> str:
    return ", ".join(repr(o) for o in options) if options else "(none)"


def _one_of(kinds: Sequence[str], words: Sequence[str]) -> str:
    """``"a whole number or 'keep'"``, ``"true, false or 'auto'"``."""
    options = [*kinds, *(repr(w) for w in words)]
    return options[0] if len(options) == 1 else ", ".join(options[:-1]) + " or " + options[-1]


def _number_text_hint(value: object) -> str:
    """For a text that reads as a number (YAML 1.1 takes ``1e6`` for text), how to write it."""
    if not isinstance(value, str):
        return ""
    try:
        x = float(value)
    except ValueError:
        return ""
    if not math.isfinite(x):
        return ""
    fixed = repr(x)
    if "e" in fixed and "." not in fixed:
        fixed = fixed.replace("e", ".0e")
    return f" (YAML reads {value} as text; write {fixed})"


class ConfigMap:
    """One mapping of a config document, read strictly; every error names its line.

    Args:
        data: The mapping's value (anything else raises).
        lines: The document's lines.
        file: The file, for errors.
        path: The mapping's path in the document.
        what: How errors name the mapping (e.g. ``"the part map"``, ``"bus"``).

    Raises:
        ConfigError: ``data`` is not a mapping.

    Attributes:
        file: The file.
        path: The mapping's path in the document.
        what: Its name in errors.
        line: The line where the mapping starts.
    """

    def __init__(
        self, data: object, lines: LineMap, file: str, path: Path = (), what: str = "the file"
    ) -> None:
        self.file = file
        self.path = tuple(path)
        self.what = what
        self._lines = lines
        self.line = lines.line(self.path)
        if not isinstance(data, dict):
            raise ConfigError(file, self.line, f"{what} must be a mapping, got {_describe(data)}")
        self._data: dict[str, object] = data

    # ---- structure
    def __contains__(self, key: object) -> bool:
        return key in self._data

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def items(self) -> Iterator[tuple[str, object]]:
        """The entries, in file order."""
        return iter(self._data.items())

    def get(self, key: str, default: object = None) -> object:
        """The raw value of ``key`` (``default`` when absent)."""
        return self._data.get(key, default)

    def key_line(self, key: str) -> int:
        """The line of ``key`` (the mapping's line when absent)."""
        return self._lines.key_line((*self.path, key)) if key in self._data else self.line

    def value_line(self, key: str | int, *more: str | int) -> int:
        """The line of the value at ``key`` (and deeper, ``more``) in this mapping."""
        return self._lines.line((*self.path, key, *more))

    def name(self, key: str) -> str:
        """How errors name the entry ``key``."""
        return f"{self.what}.{key}" if self.path else key

    def error(self, key: str | None, message: str, *, at_key: bool = False) -> ConfigError:
        """An error at the value of ``key`` (its key with ``at_key``; the mapping: None)."""
        line = self.line if key is None else self.key_line(key) if at_key else self.value_line(key)
        return ConfigError(self.file, line, message)

    def check_keys(self, allowed: Sequence[str], required: Sequence[str] = ()) -> None:
        """Raise for the first key not in ``allowed``, then for the first ``required`` missing."""
        for key in self._data:
            if key not in allowed:
                raise self.error(
                    key, f"unknown key {key!r} in {self.what}; valid: {_names(allowed)}",
                    at_key=True,
                )  # fmt: skip
        for key in required:
            if key not in self._data:
                raise self.error(None, f"{self.what}: missing required key {key!r}")

    def sub(self, key: str, what: str | None = None, *, default_empty: bool = False) -> ConfigMap:
        """The mapping at ``key`` (an empty one when absent and ``default_empty``)."""
        if key not in self._data and default_empty:
            return ConfigMap({}, self._lines, self.file, (*self.path, key), what or key)
        if key not in self._data:
            raise self.error(None, f"{self.what}: missing required key {key!r}")
        return ConfigMap(
            self._data[key], self._lines, self.file, (*self.path, key), what or self.name(key)
        )

    def _given(self, key: str, default: object) -> bool:
        if key in self._data:
            return True
        if default is None:
            raise self.error(None, f"{self.what}: missing required key {key!r}")
        return False

    # ---- values
    def word(self, key: str, words: Sequence[str]) -> str | None:
        """The value of ``key`` when it is one of ``words``, else None (absent or other).

        For a value that is a word or a number, a boolean, ...: read the word first, then,
        when it is None, the typed value with ``or_words`` so that its error names the
        words too::

            delay = bus.word("return_delay_us", ("keep",))
            if delay is None:
                us = bus.integer("return_delay_us", 0, minimum=0, or_words=("keep",))
        """
        v = self._data.get(key)
        return v if isinstance(v, str) and v in words else None

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
        what: str | None = None,
        or_words: Sequence[str] = (),
    ) -> float:
        """A finite number (an int or a float, not a bool).

        Args:
            key: The key.
            default: Value when absent (None: required).
            minimum: Smallest allowed value (inclusive).
            maximum: Largest allowed value (inclusive).
            positive: Whether it must be > 0.
            what: How errors name it (default: the key).
            or_words: Words also accepted in its place (read with :meth:`word`), named in
                the error.
        """
        if not self._given(key, default):
            return float(default)  # type: ignore[arg-type]
        return self.check_number(
            self._data[key], (key,), minimum, maximum, positive, what, or_words=or_words
        )

    def check_number(
        self,
        value: object,
        at: tuple[str | int, ...],
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
        what: str | None = None,
        *,
        or_words: Sequence[str] = (),
    ) -> float:
        """:meth:`number` for a value found at ``at`` below this mapping (e.g. a list item)."""
        name = what or self.name(str(at[0]))
        line = self.value_line(*at)
        expected = _one_of(("a finite number",), or_words)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(self.file, line, f"{name} must be {expected}, got "
                              f"{_describe(value)}{_number_text_hint(value)}")  # fmt: skip
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise ConfigError(self.file, line, f"{name} must be {expected}, got {value!r}")
        if positive and x <= 0.0:
            raise ConfigError(self.file, line, f"{name} must be > 0, got {x:g}")
        if minimum is not None and x < minimum:
            raise ConfigError(self.file, line, f"{name} must be >= {minimum:g}, got {x:g}")
        if maximum is not None and x > maximum:
            raise ConfigError(self.file, line, f"{name} must be <= {maximum:g}, got {x:g}")
        return x

    def integer(
        self,
        key: str,
        default: int | None = None,
        *,
        minimum: int | None = None,
        maximum: int | None = None,
        choices: Sequence[int] | None = None,
        noun: str = "value",
        or_words: Sequence[str] = (),
    ) -> int:
        """A whole number (an int, not a bool), within ``[minimum, maximum]``.

        Args:
            key: The key.
            default: Value when absent (None: required).
            minimum: Smallest allowed value (inclusive).
            maximum: Largest allowed value (inclusive).
            choices: The only values allowed (e.g. the supported versions), or None.
            noun: What a value is, for the error about ``choices`` (``"baud rate"``).
            or_words: Words also accepted in its place (read with :meth:`word`), named in
                the error.
        """
        if not self._given(key, default):
            return int(default)  # type: ignore[arg-type]
        v = self._data[key]
        name = self.name(key)
        if isinstance(v, bool) or not isinstance(v, int):
            expected = _one_of(("a whole number",), or_words)
            raise self.error(key, f"{name} must be {expected}, got {_describe(v)}")
        if minimum is not None and v < minimum:
            raise self.error(key, f"{name} must be >= {minimum}, got {v}")
        if maximum is not None and v > maximum:
            raise self.error(key, f"{name} must be <= {maximum}, got {v}")
        if choices is not None and v not in choices:
            valid = ", ".join(str(c) for c in choices)
            raise self.error(key, f"{name}: unsupported {noun} {v}; valid: {valid}")
        return v

    def string(self, key: str, default: str | None = None, *, what: str | None = None) -> str:
        """A non-empty text."""
        if not self._given(key, default):
            return str(default)
        v = self._data[key]
        if not isinstance(v, str) or not v:
            raise self.error(key, f"{what or self.name(key)} must be a non-empty string, got "
                             f"{_describe(v)}")  # fmt: skip
        return v

    def choice(
        self, key: str, choices: Sequence[str], default: str | None = None, noun: str = "value"
    ) -> str:
        """One of ``choices`` (the message names them all)."""
        v = self.string(key, default)
        if v not in choices:
            raise self.error(key, f"unknown {noun} {v!r} for {self.name(key)}; valid: "
                             + ", ".join(choices))  # fmt: skip
        return v

    def boolean(
        self, key: str, default: bool | None = None, *, or_words: Sequence[str] = ()
    ) -> bool:
        """``true`` or ``false`` (``or_words``: words also accepted, see :meth:`word`)."""
        if not self._given(key, default):
            return bool(default)
        v = self._data[key]
        if not isinstance(v, bool):
            expected = _one_of(("true", "false"), or_words)
            raise self.error(key, f"{self.name(key)} must be {expected}, got {_describe(v)}")
        return v

    def vector3(
        self,
        key: str,
        default: tuple[float, float, float] | None = None,
        *,
        what: str | None = None,
    ) -> tuple[float, float, float]:
        """Three finite numbers ``[x, y, z]``."""
        if not self._given(key, default):
            assert default is not None
            return default
        v = self._data[key]
        name = what or self.name(key)
        if not isinstance(v, list) or len(v) != 3:
            raise self.error(key, f"{name} must be a list of 3 numbers, got {_describe(v)}")
        x, y, z = (self.check_number(e, (key, i), what=name) for i, e in enumerate(v))
        return (x, y, z)

    def mapping(self) -> Mapping[str, object]:
        """The raw entries (read-only use)."""
        return self._data

"""Reading YAML configuration with errors that name the file and the field."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import yaml


class ConfigError(ValueError):
    """A configuration file is missing a field or has an invalid one."""

    def __init__(self, source: str | Path, field: str, problem: str):
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: field '{field}': {problem}")


def load_yaml(path: str | Path) -> dict:
    """Load a YAML mapping; a missing file or non-mapping top level raises ConfigError."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(path, "<file>", f"cannot read: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(path, "<file>", f"not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(path, "<top level>", "must be a mapping")
    return data


class Section:
    """A view of one mapping inside a config file that knows its file and dotted path."""

    def __init__(self, data: Mapping[str, Any] | None, source: str | Path, path: str = ""):
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ConfigError(source, path or "<top level>", "must be a mapping")
        self.data = data
        self.source = str(source)
        self.path = path

    def field_name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, problem: str) -> ConfigError:
        return ConfigError(self.source, self.field_name(key), problem)

    def has(self, key: str) -> bool:
        return key in self.data

    def section(self, key: str, required: bool = True) -> "Section":
        if key not in self.data:
            if required:
                raise self.error(key, "is missing")
            return Section({}, self.source, self.field_name(key))
        return Section(self.data[key], self.source, self.field_name(key))

    def number(self, key: str, default: float | None = None, *, min: float | None = None,
               max: float | None = None, positive: bool = False) -> float:
        """A finite float; `default=None` makes the field required."""
        if key not in self.data:
            if default is None:
                raise self.error(key, "is missing")
            return float(default)
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, f"must be finite, got {value!r}")
        if positive and value <= 0:
            raise self.error(key, f"must be > 0, got {value!r}")
        if min is not None and value < min:
            raise self.error(key, f"must be >= {min}, got {value!r}")
        if max is not None and value > max:
            raise self.error(key, f"must be <= {max}, got {value!r}")
        return value

    def vector(self, key: str, length: int, default: list[float] | None = None) -> list[float]:
        if key not in self.data:
            if default is None:
                raise self.error(key, "is missing")
            return [float(x) for x in default]
        value = self.data[key]
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.error(key, f"must be a list of {length} numbers, got {value!r}")
        out = []
        for i, x in enumerate(value):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)):
                raise self.error(key, f"element {i} must be a finite number, got {x!r}")
            out.append(float(x))
        return out

    def string(self, key: str, default: str | None = None, choices: tuple[str, ...] | None = None) -> str:
        if key not in self.data:
            if default is None:
                raise self.error(key, "is missing")
            return default
        value = self.data[key]
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def boolean(self, key: str, default: bool | None = None) -> bool:
        if key not in self.data:
            if default is None:
                raise self.error(key, "is missing")
            return default
        value = self.data[key]
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def unknown_keys(self, allowed: set[str]) -> None:
        """Refuse keys that are not in `allowed` (catches typos such as 'max_ccc')."""
        for key in self.data:
            if key not in allowed:
                raise self.error(str(key), f"is not a known field (known: {', '.join(sorted(allowed))})")

"""Flight-parameter posteriors of a calibrated vehicle, and draws from them for ensemble members.

What a calibration file carries today (`glider-sim gap --out DIR`):
- `DIR/vehicle_updated.yaml`: the vehicle with the calibrated values and the named effects, no spreads;
- `DIR/summary.json` beside it: `named_effects[i].params` with `stderr` (least-squares (JᵀJ)⁻¹s²).
Read here, in this order (a later source overrides an earlier one for the same parameter):
1. summary.json beside the vehicle file: every named effect parameter with a finite stderr > 0;
2. a `posterior:` mapping in the vehicle YAML, `{dotted.path: {mean: x, std: s}}` with paths into
   the YAML (e.g. `hydrodynamics.K_D0`, `effects.cg_lateral_offset.y_mm`): the form the MAP
   calibration of issue 10 is to write (posterior std per parameter).
Each member draws every parameter independently from N(mean, std²); correlations are not carried
because neither source has them.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np

from glider_sim.config import ConfigError, load_yaml


def read_posterior(vehicle_path: str | Path) -> dict[str, tuple[float, float]]:
    """{dotted YAML path: (mean, std)} for the vehicle file; {} when it carries no posterior."""
    vehicle_path = Path(vehicle_path)
    raw = load_yaml(vehicle_path)
    out: dict[str, tuple[float, float]] = {}
    summary = vehicle_path.parent / "summary.json"
    if summary.is_file():
        try:
            named = json.loads(summary.read_text()).get("named_effects") or []
        except (OSError, ValueError) as exc:
            raise ConfigError(summary, "<file>", f"cannot read the calibration summary: {exc}") from None
        for effect in named:
            name = effect.get("name")
            for key, value in (effect.get("params") or {}).items():
                std = (effect.get("stderr") or {}).get(key)
                if isinstance(std, (int, float)) and math.isfinite(std) and std > 0:
                    out[f"effects.{name}.{key}"] = (float(value), float(std))
    block = raw.get("posterior")
    if block is not None:
        if not isinstance(block, dict):
            raise ConfigError(vehicle_path, "posterior", "must be a mapping {dotted.path: {mean, std}}")
        for path, entry in block.items():
            field = f"posterior.{path}"
            if not isinstance(entry, dict) or set(entry) - {"mean", "std"} or "std" not in entry:
                raise ConfigError(vehicle_path, field, f"must be {{mean: x, std: s}}, got {entry!r}")
            std = entry["std"]
            mean = entry.get("mean", _lookup(raw, path, vehicle_path, field))
            for key, value in (("mean", mean), ("std", std)):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise ConfigError(
                        vehicle_path, f"{field}.{key}", f"must be a finite number, got {value!r}"
                    )
            if std < 0:
                raise ConfigError(vehicle_path, f"{field}.std", f"must be >= 0, got {std!r}")
            _lookup(raw, path, vehicle_path, field)  # the parameter must exist
            out[str(path)] = (float(mean), float(std))
    return out


def _lookup(raw: dict, path: str, source, field: str):
    node = raw
    for key in str(path).split("."):
        if not isinstance(node, dict) or key not in node:
            raise ConfigError(source, field, f"'{path}' is not a parameter of the vehicle file")
        node = node[key]
    return node


def draw_vehicle_raw(
    raw: dict, posterior: dict[str, tuple[float, float]], rng: np.random.Generator
) -> tuple[dict, dict]:
    """A copy of the vehicle mapping with each posterior parameter drawn from N(mean, std²), and the draws."""
    out = copy.deepcopy(raw)
    out.pop("posterior", None)
    drawn = {}
    for path in sorted(posterior):
        mean, std = posterior[path]
        value = float(rng.normal(mean, std)) if std > 0 else mean
        keys = path.split(".")
        node = out
        for key in keys[:-1]:
            node = node.setdefault(key, {})
        node[keys[-1]] = value
        drawn[path] = value
    return out, drawn

"""The measured-data table (CSV, see `glider-sim simulate`): one row per time stamp, NaN = not measured."""
from __future__ import annotations

import csv
import math
from pathlib import Path

from glider_sim.config import ConfigError

COLUMNS = ("time_s", "depth_m", "pressure_dbar", "pitch_deg", "roll_deg", "heading_deg", "pump_cc",
           "battery_mm", "wingtip_deg", "roll_mass_mm", "rudder_deg", "lat_deg", "lon_deg", "east_m",
           "north_m", "density_kgm3", "temperature_c", "salinity_psu", "speed_mps", "altitude_m")


def _fmt(value) -> str:
    if value is None:
        return "nan"
    value = float(value)
    if math.isnan(value):
        return "nan"
    # 6 significant digits, and at least millisecond resolution for large values (epoch times)
    return f"{value:.6g}" if abs(value) < 1e5 else f"{value:.3f}"


def write_table(path: str | Path, rows: list[dict], metadata: dict | None = None,
                columns: tuple[str, ...] = COLUMNS) -> None:
    """Write rows (dicts keyed by column name; missing keys become NaN) with `# key: value` metadata."""
    with open(path, "w", newline="") as fh:
        for key, value in (metadata or {}).items():
            fh.write(f"# {key}: {value}\n")
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_fmt(row.get(c)) for c in columns])


def read_table(path: str | Path) -> tuple[dict[str, list[float]], dict[str, str]]:
    """Read a measured-data CSV: returns (columns -> values, metadata). Errors name the file and field."""
    metadata: dict[str, str] = {}
    lines = []
    with open(path, newline="") as fh:
        for line in fh:
            if line.startswith("#"):
                key, _, value = line[1:].partition(":")
                metadata[key.strip()] = value.strip()
            elif line.strip():
                lines.append(line)
    reader = csv.reader(lines)
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ConfigError(path, "<header>", "no header row") from None
    if "time_s" not in header:
        raise ConfigError(path, "time_s", "required column is missing")
    data: dict[str, list[float]] = {h: [] for h in header}
    for lineno, row in enumerate(reader, start=2):
        if len(row) != len(header):
            raise ConfigError(path, f"row {lineno}", f"has {len(row)} values for {len(header)} columns")
        for h, cell in zip(header, row):
            try:
                data[h].append(float(cell) if cell.strip() else math.nan)
            except ValueError:
                raise ConfigError(path, f"{h} (row {lineno})", f"not a number: {cell!r}") from None
    times = data["time_s"]
    if any(not math.isfinite(t) for t in times) or any(b <= a for a, b in zip(times, times[1:])):
        raise ConfigError(path, "time_s", "must be finite and strictly increasing")
    return data, metadata

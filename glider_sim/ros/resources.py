"""Where the shipped configuration lives (a source checkout, or the installed package's share
folder found through the ament index), and how a scenario named in a params file is found."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from glider_sim.config import ConfigError

PACKAGE = "glider_sim"
SOURCE_CONFIG = Path(__file__).resolve().parents[2] / "config"     # in a source checkout
SCENARIO_FOLDERS = ("missions", "scenarios")                           # where names are looked up


def share_dir() -> Path | None:
    """share/glider_sim of the installed package: through the ament index (AMENT_PREFIX_PATH, as
    `ros2 run` resolves it), else under the running interpreter's prefix."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_path  # lazy: optional
        try:
            return get_package_share_path(PACKAGE)
        except (PackageNotFoundError, ValueError, OSError):    # OSError: AMENT_PREFIX_PATH unset
            pass
    except ImportError:
        pass
    candidate = Path(sys.prefix) / "share" / PACKAGE
    return candidate if candidate.is_dir() else None


def config_dirs() -> list[Path]:
    """The config folders to search: the source checkout's first (when run from one), then the
    installed share/glider_sim/config."""
    dirs = [SOURCE_CONFIG] if SOURCE_CONFIG.is_dir() else []
    share = share_dir()
    if share is not None and (share / "config").is_dir() and (share / "config") not in dirs:
        dirs.append(share / "config")
    return dirs


def config_path(relative: str) -> Path:
    """A shipped config file, e.g. 'vehicles/tsukuyomi.yaml'."""
    for base in config_dirs():
        if (base / relative).is_file():
            return base / relative
    raise ConfigError(relative, "<file>", "no such shipped config file (searched "
                      + ", ".join(str(d) for d in config_dirs()) + ")")


def find_scenario(value: str, params_files=(), field: str = "scenario") -> Path:
    """A scenario or mission file named in a params file or on the command line: an absolute path;
    a path relative to a params file's folder, the current folder or a config folder; or a name
    ('virtual_mooring', 'missions/virtual_mooring.yaml') under config/missions or config/scenarios.
    A file found nowhere is a ConfigError naming every folder searched."""
    path = Path(os.path.expanduser(value))
    if path.is_absolute():
        if path.is_file():
            return path
        raise ConfigError(value, field, "no such file")
    bases = [Path(f).resolve().parent for f in params_files] + [Path.cwd()] + config_dirs()
    bases += [d / sub for d in config_dirs() for sub in SCENARIO_FOLDERS]
    searched = []
    for base in bases:
        for candidate in (base / path, base / path.with_name(path.name + ".yaml")):
            if candidate.is_file():
                return candidate.resolve()
        if base not in searched:
            searched.append(base)
    raise ConfigError(value, field, "not found; searched " + ", ".join(str(b) for b in searched))

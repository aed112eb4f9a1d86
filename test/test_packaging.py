"""Packaging / CI contract tests.

(c) needs the package installed into the running interpreter's prefix
(`make install`, which `make test` does first).
"""
import os
import re
import stat
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PIN_RE = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([A-Za-z0-9.+!_-]+)$")


def _norm(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def _read_pins(path):
    pins = {}
    for raw in path.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = PIN_RE.match(line)
        assert m, f"{path.name}: line not pinned exactly with '==': {raw!r}"
        pins[_norm(m.group(1))] = m.group(2)
    return pins


def test_package_xml_parses():
    root = ET.parse(REPO / "package.xml").getroot()
    assert root.tag == "package"
    assert root.get("format") == "3"
    assert root.findtext("name") == "glider_sim"
    assert root.findtext("export/build_type") == "ament_python"
    assert root.findtext("license") == "Apache-2.0"
    exec_deps = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "std_msgs", "sensor_msgs", "nav_msgs", "geometry_msgs",
            "rosgraph_msgs", "std_srvs", "diagnostic_msgs"} <= exec_deps


def test_requirements_exactly_pinned():
    pins = _read_pins(REPO / "requirements.txt")
    for required in ("ros-jazzy-rclpy", "ros-jazzy-common-interfaces",
                     "ros-jazzy-rmw-fastrtps-cpp", "numpy", "scipy", "mcap"):
        assert required in pins, f"requirements.txt lacks {required}"


def test_bench_requirements_pinned_and_separate():
    bench = _read_pins(REPO / "requirements-bench.txt")
    assert "gliderflight" in bench
    assert "gliderflight" not in _read_pins(REPO / "requirements.txt")


def test_ament_index_finds_installed_package(monkeypatch):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    prefix = os.path.realpath(sys.prefix)
    existing = os.environ.get("AMENT_PREFIX_PATH", "")
    monkeypatch.setenv("AMENT_PREFIX_PATH",
                       os.pathsep.join(p for p in (sys.prefix, existing) if p))

    marker = Path(prefix, "share", "ament_index", "resource_index", "packages", "glider_sim")
    assert marker.is_file(), (f"{marker} missing: run `make install` so the package "
                              "is installed into this interpreter's prefix")
    assert os.path.realpath(get_package_prefix("glider_sim")) == prefix
    share = Path(get_package_share_directory("glider_sim"))
    assert os.path.realpath(share) == os.path.join(prefix, "share", "glider_sim")
    assert (share / "package.xml").is_file()


def test_ci_run_calls_make_test():
    ci = REPO / ".ci" / "run"
    text = ci.read_text()
    assert text.startswith("#!"), ".ci/run needs a shebang"
    assert "set -euo pipefail" in text
    assert re.search(r"^\s*(exec\s+)?make\s+test\s*$", text, re.M), ".ci/run must run `make test`"
    assert ci.stat().st_mode & stat.S_IXUSR, ".ci/run must be executable"

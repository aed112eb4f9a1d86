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

import pytest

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
            "rosgraph_msgs", "std_srvs", "diagnostic_msgs",
            "rcl_interfaces", "ament_index_python", "launch", "launch_ros"} <= exec_deps
    maintainer = root.find("maintainer")
    assert maintainer.text == "glider_sim developers"
    assert "example.com" not in maintainer.get("email") and "@" in maintainer.get("email")


def _setup_nodes():
    """setup.py's NODES: the console_scripts entry points of the nodes."""
    import ast
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "NODES":
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no NODES")


def test_every_node_is_a_console_script_and_its_ros2_run_file_is_made_from_it():
    """The installed lib/glider_sim/ (what `ros2 run` finds) holds one script per entry point, each
    calling that entry point's function; the console_scripts list has them all (make install)."""
    from importlib.metadata import entry_points
    nodes = dict(spec.replace(" ", "").split("=") for spec in _setup_nodes())
    assert {"dynamics_node", "mission_node", "schedule_node", "recorder_node", "bag_player", "pump_node",
            "battery_node", "wingtip_node", "roll_mass_node", "rudder_node"} == set(nodes)
    scripts = {e.name: e.value for e in entry_points(group="console_scripts") if e.name in nodes}
    assert scripts == nodes
    lib = Path(sys.prefix) / "lib/glider_sim"
    assert {p.name for p in lib.iterdir()} == set(nodes)
    assert not (REPO / "ros2_executables").exists()                # nothing kept by hand
    for name, target in nodes.items():
        module, function = target.split(":")
        text = (lib / name).read_text()
        assert text.startswith("#!/usr/bin/env python3\n") and os.access(lib / name, os.X_OK)
        assert f"from {module} import {function}\n" in text and f"sys.exit({function}())" in text


def test_requirements_exactly_pinned():
    pins = _read_pins(REPO / "requirements.txt")
    for required in ("ros-jazzy-rclpy", "ros-jazzy-common-interfaces",
                     "ros-jazzy-rmw-fastrtps-cpp", "numpy", "scipy", "mcap"):
        assert required in pins, f"requirements.txt lacks {required}"


def test_bench_requirements_pinned_and_separate():
    bench = _read_pins(REPO / "requirements-bench.txt")
    assert "gliderflight" in bench
    assert "gliderflight" not in _read_pins(REPO / "requirements.txt")


def test_docs_requirements_pinned_and_separate():
    """The site's tools (`make docs`, mkdocs --strict in `make test`) are pinned in their own file."""
    docs = _read_pins(REPO / "requirements-docs.txt")
    assert {"mkdocs", "mkdocs-material", "mkdocstrings", "mkdocstrings-python"} <= set(docs)
    assert not set(docs) & set(_read_pins(REPO / "requirements.txt"))
    assert "requirements-docs.txt" in (REPO / "Makefile").read_text()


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


def _install_requires():
    import ast
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            return [ast.literal_eval(e) for e in node.value.elts]
    raise AssertionError("setup.py has no install_requires")


def test_install_requires_is_declared_and_the_lock_satisfies_it():
    """setup.py declares the runtime dependencies; requirements.txt pins each one, inside the range."""
    from packaging.requirements import Requirement
    pins = _read_pins(REPO / "requirements.txt")
    required = [Requirement(r) for r in _install_requires()]
    names = {_norm(r.name) for r in required}
    assert {"ros-jazzy-rclpy", "ros-jazzy-common-interfaces", "ros-jazzy-rmw-fastrtps-cpp", "numpy",
            "scipy", "numba", "mcap", "pyyaml", "gsw", "dbdreader"} <= names
    for req in required:
        assert _norm(req.name) in pins, f"requirements.txt does not pin {req.name}"
        pinned = pins[_norm(req.name)]
        assert req.specifier.contains(pinned), f"{req} excludes the pinned {pinned}"
    assert not names & {"pytest", "rosbags", "ruff", "gliderflight"}      # test and bench tools stay out


@pytest.mark.slow
def test_pip_install_in_a_bare_venv_gives_a_working_cli(tmp_path):
    """`pip install .` outside make, in a new venv: the dependencies come with it and the CLI runs."""
    import subprocess
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = subprocess.run([str(venv / "bin/python"), "-m", "pip", "install", "-q", str(REPO)],
                         capture_output=True, text=True, timeout=1200)
    assert pip.returncode == 0, pip.stderr[-3000:]
    outside = ("PYTHONPATH", "NUMBA_CACHE_DIR", "AMENT_PREFIX_PATH")      # as outside `make`
    env = {k: v for k, v in os.environ.items() if k not in outside}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    out = subprocess.run([str(venv / "bin/glider-sim"), "steady", "--vehicle",
                          str(venv / "share/glider_sim/config/vehicles/slocum_zhou.yaml"),
                          "--pump-cc", "-233", "--battery-mm", "8.5", "--json"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    import json
    result = json.loads(out.stdout)
    assert result["speed_mps"] == __import__("pytest").approx(0.5466, abs=5e-4)   # Zhou 2012: 0.547 m/s
    code = ("import rclpy, glider_sim.ros.nodes.dynamics_node; "
            "from glider_sim.ros.resources import find_scenario; print(find_scenario('slocum_yo'))")
    probe = subprocess.run([str(venv / "bin/python"), "-c", code],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert probe.returncode == 0, probe.stderr[-3000:]
    # no AMENT_PREFIX_PATH (outside `make`): the share folder is found under the venv's prefix
    assert probe.stdout.strip() == str((venv / "share/glider_sim/config/scenarios/slocum_yo.yaml").resolve())

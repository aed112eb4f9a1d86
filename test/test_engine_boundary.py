"""The engine imports nothing from ROS: only glider_sim/ros (node adapters, message conversion) may."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROS_MODULES = ("rclpy", "rosgraph_msgs", "sensor_msgs", "nav_msgs", "std_msgs", "std_srvs",
               "diagnostic_msgs", "geometry_msgs", "builtin_interfaces", "glider_msgs_py")
# MCAP bag I/O on the mcap package alone, and the graph's vocabulary (topic names): not ROS
PURE = ("glider_msgs_py.bag", "glider_msgs_py.names")


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "glider_msgs_py":
                names.update(f"glider_msgs_py.{alias.name}" for alias in node.names)
            else:
                pure = [m for m in PURE if node.module == m or node.module.startswith(m + ".")]
                names.add(pure[0] if pure else node.module.split(".")[0])
    return names


def test_bag_io_and_names_import_no_ros_at_module_level():
    paths = sorted((ROOT / "glider_msgs_py" / "bag").glob("*.py")) + [ROOT / "glider_msgs_py" / "names.py"]
    assert len(paths) >= 8
    for module in paths:
        tree = ast.parse(module.read_text())
        top = {n.module.split(".")[0] for n in tree.body if isinstance(n, ast.ImportFrom) and n.module}
        top |= {a.name.split(".")[0] for n in tree.body if isinstance(n, ast.Import) for a in n.names}
        assert not top & (set(ROS_MODULES) - {"glider_msgs_py"}), module


def test_engine_and_control_have_no_ros_imports():
    files = [p for p in (ROOT / "glider_sim").rglob("*.py") if "ros" not in p.parts]
    files += list((ROOT / "glider_control").rglob("*.py"))
    assert len(files) > 10
    for path in files:
        ros = {m for m in imported_modules(path) if m.split(".")[0] in ROS_MODULES and m not in PURE}
        # the CLI's launch/replay commands and the launcher start nodes as processes; bag readers
        # (the launch summary, the mission report, the gap workflow) use glider_msgs_py.bag only
        allowed = set()
        assert ros <= allowed, f"{path.relative_to(ROOT)} imports {sorted(ros)}"


def test_ocean_and_forecast_import_no_ros():
    """glider_sim/ocean and glider_sim/forecast (the Dask ensemble) stay ROS-free, in source and loaded."""
    import subprocess
    import sys
    files = [p for pkg in ("ocean", "forecast") for p in (ROOT / "glider_sim" / pkg).rglob("*.py")]
    assert len(files) >= 10
    for path in files:
        ros = imported_modules(path) & set(ROS_MODULES)
        assert not ros, f"{path.relative_to(ROOT)} imports {sorted(ros)}"
    code = ("import sys, glider_sim.ocean, glider_sim.forecast.ensemble, glider_sim.cli.forecast, "
            "glider_sim.forecast.truth, glider_sim.forecast.output; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in %r))" % (ROS_MODULES,))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

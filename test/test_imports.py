"""Imports sit at the top of a module (docs/extending.md, "Layers"). A function-level import must be an
optional heavy dependency, rclpy in the message package (importable without ROS), a command's modules
in glider_sim/cli/ (loaded when the command runs), or carry a `# lazy:` comment with its reason."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OPTIONAL = {"matplotlib", "dbdreader", "xarray", "netCDF4", "distributed", "dask", "tqdm", "lz4", "zstandard",
            "ament_index_python"}


def function_level_imports(path: Path):
    text = path.read_text()
    tree = ast.parse(text)
    lines = text.splitlines()
    top = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in top:
            if isinstance(node, ast.ImportFrom):
                module = "." * node.level + (node.module or "")
            else:
                module = node.names[0].name
            yield node.lineno, module, lines[node.lineno - 1]


def allowed(path: Path, module: str, line: str) -> bool:
    rel = path.relative_to(ROOT)
    return (module.split(".")[0] in OPTIONAL or "# lazy:" in line
            or (rel.parts[0] == "glider_msgs_py" and module.split(".")[0] == "rclpy")
            or rel.parts[:2] == ("glider_sim", "cli"))


def test_function_level_imports_have_a_reason():
    packages = ("glider_sim", "glider_control", "glider_msgs_py")
    files = [p for pkg in packages for p in (ROOT / pkg).rglob("*.py")]
    assert len(files) > 80
    bad = [f"{p.relative_to(ROOT)}:{n}: {m}" for p in files for n, m, line in function_level_imports(p)
           if not allowed(p, m, line)]
    assert not bad, "function-level imports without a reason:\n" + "\n".join(bad)


def test_the_rule_catches_an_import_in_a_function(tmp_path):
    """The check itself: a project import inside a function is refused, one marked `# lazy:` is not."""
    probe = ROOT / "glider_sim" / "engine" / "frames.py"
    src = "def f():\n    from glider_sim.engine import dynamics\n    import json  # lazy: startup\n"
    fake = tmp_path / "frames.py"
    fake.write_text(src)
    found = list(function_level_imports(fake))
    assert [m for _, m, _ in found] == ["glider_sim.engine", "json"]
    assert [allowed(probe, m, line) for _, m, line in found] == [False, True]

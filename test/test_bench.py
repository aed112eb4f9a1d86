"""`make bench`'s runner (bench/run_bench.py) and the renderer of its JSON (bench/report.py): parts run by
name, results merged into the file part by part, and bad input named with its file and field. The parts
themselves are measured by `make bench`, not here."""
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))

import report  # noqa: E402
import run_bench  # noqa: E402


@pytest.fixture
def parts(monkeypatch):
    calls = []
    fake = {"alpha": lambda: calls.append("alpha") or {"x": 1.5},
            "beta": lambda: calls.append("beta") or {"y": [1, 2]}}
    monkeypatch.setattr(run_bench, "PARTS", fake)
    return calls


def test_parts_run_in_registry_order_and_merge_into_the_file(parts, tmp_path, capsys):
    out = tmp_path / "latest.json"
    run_bench.main(["--parts", "beta,alpha", "--out", str(out)])
    assert parts == ["beta", "alpha"]
    data = json.loads(out.read_text())
    assert list(data["parts"]) == ["alpha", "beta"]             # the file keeps the registry's order
    assert data["parts"]["alpha"]["figures"] == {"x": 1.5}
    first_date = data["parts"]["beta"]["date"]
    err = capsys.readouterr().err
    assert "1/2 beta: started" in err and "2/2 alpha: done" in err and str(out) in err
    run_bench.main(["--parts", "alpha", "--out", str(out)])     # a subset keeps the other parts
    data = json.loads(out.read_text())
    assert data["parts"]["beta"]["date"] == first_date and data["parts"]["beta"]["figures"] == {"y": [1, 2]}
    run_bench.main(["--parts", "alpha", "--out", str(out), "--fresh"])
    assert list(json.loads(out.read_text())["parts"]) == ["alpha"]


def test_an_unknown_part_is_refused_with_the_known_ones(parts):
    with pytest.raises(SystemExit, match="unknown part.*gamma.*the parts are alpha, beta"):
        run_bench.main(["--parts", "alpha,gamma"])
    assert parts == []


def test_a_broken_results_file_is_named(parts, tmp_path):
    out = tmp_path / "latest.json"
    out.write_text("{not json")
    with pytest.raises(SystemExit, match="latest.json: not a bench JSON file"):
        run_bench.main(["--parts", "alpha", "--out", str(out)])
    out.write_text('{"figures": {}}')
    with pytest.raises(SystemExit, match="latest.json: field 'parts' is missing"):
        run_bench.main(["--parts", "alpha", "--out", str(out)])


def test_report_renders_each_part_with_its_date_machine_and_load(parts, tmp_path):
    out = tmp_path / "latest.json"
    run_bench.main(["--parts", "alpha", "--out", str(out)])
    part = json.loads(out.read_text())["parts"]["alpha"]
    md = report.render(report.load(out))
    assert "### alpha" in md and part["date"] in md and f"{part['machine']['cpu_count']} cores" in md
    assert f"load average (1 min) {part['load_average_before'][0]} before" in md
    assert "| `x` | `1.5` |" in md


def test_report_names_the_file_and_the_missing_field(tmp_path):
    with pytest.raises(ValueError, match="missing.json: no bench results"):
        report.load(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="f.json: parts.engine: field 'machine' is missing"):
        report.render({"parts": {"engine": {"date": "d", "wall_s": 1, "figures": {}}}}, "f.json")


def test_a_part_the_file_lacks_is_named_as_not_measured(parts, tmp_path):
    out = tmp_path / "latest.json"
    run_bench.main(["--parts", "alpha", "--out", str(out)])
    md = report.render(report.load(out), "x.json", tuple(run_bench.PARTS))
    assert "Not measured in `x.json`: beta" in md and "### beta" not in md


def test_the_committed_results_are_parts_of_the_bench():
    """The performance page is rendered from the committed file: it holds registered parts only."""
    data = report.load(report.RESULTS)
    assert data["parts"] and set(data["parts"]) <= set(run_bench.PARTS), sorted(data["parts"])
    assert report.registered_parts() == tuple(run_bench.PARTS)
    page = Path(__file__).resolve().parent.parent / "docs" / "performance.md"
    assert report.BENCH_MARKER in page.read_text()

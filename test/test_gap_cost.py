"""The gap workflow's cost is bounded and reported: advance() stops a diverged state at once instead of
shrinking its substep towards zero, a window started from a measured tumble costs no more than a flight,
every kernel chain has a step budget proportional to its simulated time, a budget stop is a failed
model that the search goes past and the verdict names, and the cost is in --json and report.md."""
import math
import re
from pathlib import Path

import numpy as np
import pytest

from glider_sim.engine import dynamics as dyn
from glider_sim.engine.vehicle import config_path
from glider_sim.gap import cost
from glider_sim.gap import hindcast as hc
from glider_sim.gap.data import load_measured
from glider_sim.gap.measured import write_table
from glider_sim.gap.report import write
from glider_sim.gap.segment import segment
from glider_sim.gap.synthetic import generate, generate_mission
from glider_sim.gap.workflow import run_gap

MISSION = Path(__file__).parent / "data" / "gap_yo_mission.yaml"


@pytest.fixture(scope="module")
def yo_csv(tmp_path_factory, zhou):
    rows, meta = generate(MISSION, zhou, {"battery_position_bias": {"mm": 1.0}}, seed=21)
    path = tmp_path_factory.mktemp("cost") / "yo.csv"
    write_table(path, rows, meta)
    return path


@pytest.fixture(scope="module")
def yo_ctx(yo_csv, zhou):
    m = load_measured(yo_csv, zhou)
    return hc.make_context(m, zhou, segment(m))


def test_a_blown_up_state_is_stopped_at_once(zhou):
    """A finite state far outside any glider's motion (an explicit step that diverged) made the stability
    control take 2/λ ∝ 1/speed substeps: ~1e-16 s at 1e15 m/s, an endless loop. advance() now marks it
    NaN after one substep count, and a physical state still integrates the whole interval."""
    spec = hc.model_spec(zhou, {})
    prof, dz = np.zeros((5, 2)), 1000.0
    prof[dyn.PROF_RHO] = zhou.reference_density
    sb = np.array([[1e6]])
    u = np.array(dyn.kernel_inputs(0.0, 0.0))
    x = np.zeros(12)
    x[2], x[6:9] = 500.0, (3e7, -2e7, 1e7)
    info = np.zeros(dyn.NINFO)
    dyn.advance(x, dyn.FREE, 0.0, 10.0, 2.0, u, spec.P, prof, dz, np.zeros(1), np.zeros(1), sb, info)
    assert np.all(np.isnan(x)) and info[dyn.INFO_STEPS] == 1.0
    x = np.zeros(12)
    x[2], x[6] = 500.0, 0.4
    info = np.zeros(dyn.NINFO)
    dyn.advance(x, dyn.FREE, 0.0, 10.0, 2.0, u, spec.P, prof, dz, np.zeros(1), np.zeros(1), sb, info)
    assert np.all(np.isfinite(x)) and info[dyn.INFO_STEPS] >= 5.0      # 10 s at most 2 s a substep


def test_a_window_started_from_a_tumbling_measurement_costs_no_more_than_a_flight(yo_ctx, zhou):
    """A window re-initialised from a measured state the kernel cannot fly for long (rolled 138°, pitched
    75°, as a tumbling ascent logs it) keeps its first row; the kernel flies out of it or diverges, and
    either way it takes no more than 10 substeps per simulated second (the nominal 0.5-2 s substeps take
    0.5-2)."""
    ctx = yo_ctx
    w = ctx.windows.subset(np.arange(len(ctx.windows.starts)))       # all unchained
    init = np.array([ctx.meas_state(s) for s in w.starts])
    k = int(np.argmax([p in ("dive", "climb") for p in w.phase]))
    init[k, 3], init[k, 4] = math.radians(138.0), math.radians(75.0)
    run = hc.simulate(ctx, hc.model_spec(zhou, {}), w, init)
    sl = list(run.window_slices())[k]
    assert np.all(np.isfinite(run.out[sl][0])) and not run.stopped
    seconds = (w.lengths[k] - 1) * ctx.m.dt
    assert 0 < run.steps[k] <= 10 * seconds
    assert np.all(run.steps > 0)


def test_the_step_budget_stops_a_chain_and_says_where(yo_ctx, zhou):
    """With the default budget no chain is near it on this data; with a budget below the nominal 2 s
    substep's 0.5 per second every chain stops where it runs out, its remaining rows NaN (a failed model),
    and the stop is recorded with its window and time."""
    ctx = yo_ctx
    spec = hc.model_spec(zhou, {})
    run = hc.simulate(ctx, spec, ctx.windows)
    assert not run.stopped
    simulated = np.array([(n - 1) * ctx.m.dt for n in ctx.windows.lengths])
    assert run.steps.sum() / simulated.sum() < 0.2 * cost.STEP_BUDGET_PER_S
    stops_before = len(ctx.cost.stopped)
    budget = ctx.step_budget_per_s
    ctx.step_budget_per_s = 0.2
    try:
        stiff = hc.simulate(ctx, spec, ctx.windows)
    finally:
        ctx.step_budget_per_s = budget
    assert stiff.stopped and not stiff.ok
    first = stiff.stopped[0]
    heads = [w for w in range(len(ctx.windows.starts)) if w == 0 or not ctx.windows.chain[w]]
    head = max(h for h in heads if h <= first["window"])
    chain_s = sum(simulated[head:next((h for h in heads if h > head), len(simulated))])
    assert first["steps"] == pytest.approx(0.2 * chain_s, abs=2)      # the budget, then one more
    sl = list(stiff.window_slices())[first["window"]]
    t = ctx.m.t[stiff.rows[sl]] - ctx.m.t[0]
    later = t > first["t_s"] + ctx.m.dt
    assert later.any() and np.all(np.isnan(stiff.out[sl][later]))
    assert 0.0 <= first["t_s"] <= ctx.m.t[-1] - ctx.m.t[0]
    recorded = ctx.cost.stopped[stops_before:]
    assert len(recorded) == len(stiff.stopped) and recorded[0]["run"] == "full"
    text = cost.too_stiff(recorded[0])
    assert re.fullmatch(r"too stiff: [\d,.]+( M)? steps in window \d+ at t = [\d,]+ s", text), text
    assert cost.too_stiff({"steps": 2_100_000, "window": 14, "t_s": 31200.0}) == \
        "too stiff: 2.1 M steps in window 14 at t = 31,200 s"


def test_the_search_goes_past_a_budget_stopped_candidate_and_the_verdict_names_it(yo_csv, zhou, tmp_path,
                                                                                 monkeypatch):
    """Every run of the lateral-CG candidate is made too stiff (a budget far below the nominal substeps):
    the search counts it as a failed model, still names the hidden battery bias, and the verdict, --json
    and report.md say which runs the budget stopped; the cost figures are there."""
    nominal = hc.model_spec(zhou, {}).P[dyn.Param.FM_Y]
    simulate = hc.simulate

    def stiff_lateral_cg(ctx, spec, windows, init=None):
        budget = ctx.step_budget_per_s
        if spec.P[dyn.Param.FM_Y] != nominal:
            ctx.step_budget_per_s = 0.01
        try:
            return simulate(ctx, spec, windows, init)
        finally:
            ctx.step_budget_per_s = budget
    monkeypatch.setattr(hc, "simulate", stiff_lateral_cg)
    result = run_gap(yo_csv, zhou)
    assert [n["name"] for n in result["named_effects"]] == ["battery_position_bias"], result["verdict"]
    c = result["cost"]
    assert c["budget_stopped_runs"] > 0 and "stopped by the step budget" in result["verdict"]
    assert "too stiff:" in result["verdict"]
    assert c["model_evaluations"] == result["model_evaluations"] > 10
    assert c["simulated_s"] == result["simulated_s"] > 0 and 0 < c["kernel_wall_s"] < c["wall_s"]
    slowest = c["slowest_run"]
    assert slowest["wall_s"] > 0 and slowest["steps"] > 0 and slowest["heaviest_window_steps"] > 0
    summary = write(result, tmp_path / "gap")
    assert summary["cost"]["budget_stopped_runs"] == c["budget_stopped_runs"]
    text = (tmp_path / "gap" / "report.md").read_text()
    assert "## Cost" in text and "slowest run:" in text and "too stiff:" in text


@pytest.mark.slow
def test_the_lateral_cg_mooring_that_spun_is_named_with_no_budget_stop(tmp_path):
    """The default mooring flown by the controller with a hidden 3 mm lateral CG offset, logged every 10 s
    (sensor-noise seed 2): the truth tumbles in an ascent, the named model's full run re-starts a window
    from that measured tumble, and the kernel's step control used to chase the diverged state to
    ~1e-16 s substeps. The offset is named within 10 %, and no run meets the step budget."""
    mission = config_path("missions/virtual_mooring.yaml")
    rows, meta = generate_mission(mission, {"cg_lateral_offset": {"y_mm": 3.0}}, seed=2, period_s=10.0)
    csv = tmp_path / "mooring.csv"
    write_table(csv, rows, meta)
    from glider_control.config import load_mission
    result = run_gap(csv, load_mission(mission).scenario.vehicle)
    named = {n["name"]: n["params"] for n in result["named_effects"]}
    assert named["cg_lateral_offset"]["y_mm"] == pytest.approx(3.0, rel=0.1), result["verdict"]
    c = result["cost"]
    assert c["budget_stopped_runs"] == 0
    assert c["kernel_steps"] < 0.1 * cost.STEP_BUDGET_PER_S * c["simulated_s"]


def test_the_hindcast_table_takes_each_data_row_from_the_later_window(yo_ctx, zhou):
    """hindcast_table (built column-wise, so that its cost goes with the rows and not their square) has one
    row per data row the run reached, in time order, from that row's last run row: where two windows share
    a boundary row, the later window's state at its start."""
    spec = hc.model_spec(zhou, {})
    run = hc.simulate(yo_ctx, spec, yo_ctx.windows)
    table = hc.hindcast_table(yo_ctx, run, spec)
    assert [r["time_s"] for r in table] == list(yo_ctx.m.t[np.unique(run.rows)])
    shared = [s for s in run.windows.starts[1:] if s in set(run.windows.starts + run.windows.lengths - 1)]
    assert shared                                   # the yos' windows share their boundary rows
    by_time = {r["time_s"]: r for r in table}
    for w, s in enumerate(run.windows.starts):
        r0 = int(np.sum(run.windows.lengths[:w]))           # the window's first run row
        row = by_time[yo_ctx.m.t[s]]
        assert row["depth_m"] == run.out[r0, 2] + spec.depth_offset_m
        pitch = math.degrees(run.out[r0, 4]) + spec.pitch_bias_deg
        assert row["pitch_deg"] == pytest.approx(pitch, abs=1e-12)
        assert 0.0 <= row["heading_deg"] < 360.0
        assert row["pump_cc"] == yo_ctx.m.col("pump_cc")[s] or math.isnan(row["pump_cc"])


def test_the_periodogram_is_scipys_lomb_scargle_and_finds_a_hidden_period():
    """locate.lomb_scargle (two trigonometric evaluations per sample and frequency, so that residual_shape's
    cost on a 1 s log stays small) gives scipy.signal.lombscargle's power on an unevenly sampled series, and
    dominant_period finds the period of a sinusoid buried in noise twice its amplitude."""
    from scipy.signal import lombscargle

    from glider_sim.gap.locate import dominant_period, lomb_scargle
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0.0, 20000.0, 3000))
    v = 0.5 * np.sin(2 * math.pi * t / 1300.0) + rng.normal(0.0, 1.0, len(t))
    omega = 2 * math.pi / np.geomspace(30.0, 10000.0, 300)
    ours, theirs = lomb_scargle(t, v - v.mean(), omega), lombscargle(t, v - v.mean(), omega)
    np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9 * theirs.max())
    assert dominant_period(t, v) == pytest.approx(1300.0, rel=0.02)

"""Hidden-effect tests of the model-gap workflow (issue 5).

A seeded generator draws an effect of the library with a magnitude between 1x and 3x its documented
detectability threshold (glider_sim.gap.synthetic.DETECTABLE), flies the test mission
(test/data/gap_yo_mission.yaml: Zhou's Slocum, 1.5 h of 0-120 m yos) with realistic sensor noise, and
hands the workflow only the measured-data CSV and the nominal vehicle.
"""
from pathlib import Path

import numpy as np
import pytest

from glider_sim.gap.measured import write_table
from glider_sim.gap.synthetic import DETECTABLE, draw_hidden, generate, parameter_error
from glider_sim.gap.workflow import run_gap

pytestmark = pytest.mark.slow              # a gap search per hidden effect

MISSION = Path(__file__).parent / "data" / "gap_yo_mission.yaml"
EFFECTS = sorted(DETECTABLE)
BANDS = [(1.0, 1.5), (1.5, 2.2), (2.2, 3.0)]        # three magnitudes per effect, all above threshold


def _run(tmp_path, vehicle, effects, seed, **kw):
    rows, meta = generate(MISSION, vehicle, effects, seed=seed, **kw)
    path = tmp_path / "measured.csv"
    write_table(path, rows, meta)
    return run_gap(path, vehicle)


@pytest.mark.parametrize("name,band", [(n, b) for n in EFFECTS for b in range(3)])
def test_hidden_effect_is_named_fitted_and_closes_the_gap(tmp_path, zhou, name, band):
    rng = np.random.default_rng([EFFECTS.index(name), band, 5])
    factor = rng.uniform(*BANDS[band])
    hidden = draw_hidden(name, rng, factor)
    r = _run(tmp_path, zhou, hidden, seed=100 + 3 * EFFECTS.index(name) + band)
    named = {n["name"]: n["params"] for n in r["named_effects"]}
    assert set(named) == {name}, (hidden, r["verdict"])
    assert not r["ambiguous"]
    assert parameter_error(name, hidden[name], named[name]) < 0.20, (hidden, named)
    assert r["gap_channels_before"], "a hidden effect above threshold leaves a significant gap"
    for c in r["gap_channels_before"]:
        assert r["gap_shrink_per_channel"][c] >= 0.80, (c, r["rmse_before"], r["rmse_after"])
    assert r["gap_shrink"] >= 0.80


@pytest.mark.parametrize("seed", range(10))
def test_clean_data_names_nothing(tmp_path, zhou, seed):
    r = _run(tmp_path, zhou, {}, seed=seed)
    assert r["named_effects"] == [] and r["ambiguous"] == []
    assert r["unexplained_channels"] == [], r["verdict"]
    assert r["verdict"].startswith("no significant gap")


@pytest.mark.parametrize("hidden", [
    {"pump_volume_bias": {"cc": 12.0}, "pitch_sensor_bias": {"deg": 0.8}},
    {"cg_lateral_offset": {"y_mm": -1.0}, "hull_compressibility": {"epsilon_per_pa": 2.0e-10}},
])
def test_two_hidden_effects_are_both_named(tmp_path, zhou, hidden):
    r = _run(tmp_path, zhou, hidden, seed=7)
    named = {n["name"]: n["params"] for n in r["named_effects"]}
    assert set(named) == set(hidden), r["verdict"]
    for name, true in hidden.items():
        assert parameter_error(name, true, named[name]) < 0.20, (name, true, named[name])
    assert r["gap_shrink"] >= 0.80


def test_internal_wave_outside_the_library_is_reported_unexplained(tmp_path, zhou):
    """A sinusoidal internal-wave vertical current (3 m, 15 min): nothing in the library has that shape."""
    r = _run(tmp_path, zhou, {}, seed=3, internal_wave=(3.0, 900.0))
    assert r["named_effects"] == [] and r["ambiguous"] == [], r["verdict"]
    assert "depth" in r["unexplained_channels"]
    assert "unexplained residual" in r["verdict"]
    shape = next(s for s in r["residual_shape"] if s["channel"] == "depth")
    assert abs(shape["period_s"] - 900.0) < 0.15 * 900.0
    assert any(t["term"].startswith(("sin", "cos")) for t in shape["terms"])

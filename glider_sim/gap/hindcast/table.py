"""The hindcast table: one row per data row, with the flight products and the per-dive summary columns."""
from __future__ import annotations

import numpy as np

from glider_sim.engine import dynamics as dyn
from glider_sim.engine.frames import wrap_360
from glider_sim.gap.hindcast.inputs import ModelSpec, filled
from glider_sim.gap.hindcast.kernel import O_AOA, O_MODE, O_SPEED, O_ZDOT, Context, Run

FLIGHT_COLUMNS = ("angle_of_attack_deg", "vertical_water_velocity_mps")


FLIGHT_PRODUCTS = ("speed_mps",) + FLIGHT_COLUMNS      # hindcast_table takes them from a flight model


DIVE_COLUMNS = ("dive", "t_start_s", "t_end_s", "duration_s", "time_free_s", "through_water_m",
                "current_east_mps", "current_north_mps", "sigma_east_mps", "sigma_north_mps",
                "m_water_vx", "m_water_vy", "m_initial_water_vx", "m_initial_water_vy")


def hindcast_table(ctx: Context, run: Run, spec: ModelSpec, products=None) -> list[dict]:
    """The full run as measured-data table rows (reading space), with the products of a flight model:
    speed_mps = modelled speed through water, the angle of attack, and the vertical water velocity
    w = −(measured − modelled depth rate), + up (Merckelbach et al. 2010, §2: w_water = w_measured −
    w_glider). With `products` (glider_sim.gap.flight_model.Products) those three columns are the
    pitch-driven model's, not the 6-DOF run's."""
    m = ctx.m
    # the last run row of each data row (consecutive windows share their boundary row), in row order
    data_rows, first = np.unique(run.rows[::-1], return_index=True)
    o = run.out[len(run.rows) - 1 - first]
    depth_rate = np.gradient(filled(m.col("depth_m"), np.nan), m.t)[data_rows]      # measured, + down
    cols = {"time_s": m.t[data_rows], "depth_m": o[:, 2] + spec.depth_offset_m,
            "pitch_deg": np.degrees(o[:, 4]) + spec.pitch_bias_deg,
            "roll_deg": np.degrees(o[:, 3]), "heading_deg": wrap_360(np.degrees(o[:, 5])),
            "north_m": o[:, 0], "east_m": o[:, 1], "speed_mps": o[:, O_SPEED],
            "angle_of_attack_deg": np.degrees(o[:, O_AOA]),
            "vertical_water_velocity_mps": np.where(o[:, O_MODE] != dyn.RESTING, -(depth_rate - o[:, O_ZDOT]),
                                                    np.nan)}
    for c in ("pump_cc", "battery_mm", "wingtip_deg", "roll_mass_mm", "rudder_deg", "density_kgm3",
              "temperature_c", "salinity_psu"):
        cols[c] = m.col(c)[data_rows]
    if products is not None:
        for c in FLIGHT_PRODUCTS:
            cols[c] = np.asarray(getattr(products, c))[data_rows]
    names = list(cols)
    return [dict(zip(names, values)) for values in zip(*(cols[c].tolist() for c in names))]

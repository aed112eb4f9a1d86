"""What the gap workflow's model runs cost, and the kernel's step budget.

Every hindcast kernel run (hindcast.simulate) counts the integrator's substeps per window. Each chain of
windows gets a budget of STEP_BUDGET_PER_S substeps per simulated second; a chain that passes it stops
there, its remaining rows are NaN (as after a divergence, so the search sees a model it cannot fly) and
the stop is recorded here, to be named in the verdict. RunCost adds up the evaluations, simulated and
wall seconds and keeps the slowest run with its heaviest window.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Substeps allowed per simulated second of a chain: 100x the rate of the nominal 2 s substep and 25x that
# of the 0.5 s surface substep (hindcast.H_DEEP, H_SURFACE), room for the stability control's shortening
# while the hull pierces the surface; what a chain costs at most is proportional to its simulated time
# (docs/gap_cost.md gives the rates measured on every data shape).
STEP_BUDGET_PER_S = 50.0


@dataclass
class RunCost:
    """The cost of every kernel run of one workflow: evaluations, simulated seconds, kernel wall seconds and
    substeps, the slowest run and the runs the step budget stopped. `starts` (the record's window
    start rows) and `t` (its row times) map a run's windows onto the record's window numbers and times."""
    starts: np.ndarray
    t: np.ndarray
    evaluations: int = 0
    simulated_s: float = 0.0
    wall_s: float = 0.0
    steps: int = 0
    slowest: dict | None = None
    stopped: list = field(default_factory=list)

    def _window(self, start_row: int) -> int:
        return int(np.searchsorted(self.starts, start_row))

    def add(self, run, simulated_s: float, wall_s: float, full: bool) -> None:
        """Count one run (a hindcast.Run with its per-window steps and budget stops)."""
        self.evaluations += 1
        self.simulated_s += simulated_s
        self.wall_s += wall_s
        steps = run.steps if run.steps is not None else np.zeros(len(run.windows.starts))
        self.steps += int(steps.sum())
        for s in run.stopped:
            row = int(run.windows.starts[s["window"]])
            self.stopped.append({**s, "window": self._window(row),
                                 "run": "full" if full else "fit"})
        if self.slowest is None or wall_s > self.slowest["wall_s"]:
            w = int(np.argmax(steps)) if len(steps) else 0
            row = int(run.windows.starts[w]) if len(steps) else 0
            self.slowest = {"wall_s": wall_s, "run": "full" if full else "fit",
                            "windows": len(run.windows.starts), "simulated_s": simulated_s,
                            "steps": int(steps.sum()), "heaviest_window": self._window(row),
                            "heaviest_window_phase": run.windows.phase[w] if len(steps) else None,
                            "heaviest_window_t_s": float(self.t[row] - self.t[0]),
                            "heaviest_window_steps": int(steps[w]) if len(steps) else 0,
                            "stopped_by_budget": bool(run.stopped)}

    def summary(self, workflow_wall_s: float) -> dict:
        """The figures the report and --json give."""
        return {"model_evaluations": self.evaluations, "simulated_s": self.simulated_s,
                "wall_s": workflow_wall_s, "kernel_wall_s": self.wall_s, "kernel_steps": self.steps,
                "steps_per_simulated_s": self.steps / self.simulated_s if self.simulated_s else 0.0,
                "step_budget_per_s": STEP_BUDGET_PER_S, "slowest_run": self.slowest,
                "budget_stopped_runs": len(self.stopped), "budget_stopped": self.stopped[:20]}


def too_stiff(stop: dict) -> str:
    """'too stiff: 2.1 M steps in window 14 at t = 31,200 s' for one budget stop."""
    n = stop["steps"]
    count = f"{n / 1e6:.1f} M" if n >= 1e5 else f"{n:,}"
    return f"too stiff: {count} steps in window {stop['window']} at t = {stop['t_s']:,.0f} s"


def verdict_note(stopped: list) -> str:
    """What the verdict adds when the step budget stopped runs ('' when it stopped none)."""
    if not stopped:
        return ""
    full = [s for s in stopped if s["run"] == "full"]
    first = (full or stopped)[0]
    return (f"; {len(stopped)} model run(s) stopped by the step budget and counted as failed models "
            f"({len(full)} full), first {too_stiff(first)}")

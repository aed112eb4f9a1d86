"""Fly the comet 2019 missions on their real segments (hindcast and forecast cases) with
`glider-sim mission --slocum ... --replay`, and write docs/slocum_missions/comparison.md and the plots.
The held-out hindcasts fly with the trim estimated on another segment (`--trim-from`, CALIBRATIONS).

    .venv/bin/python docs/slocum_missions/scripts/compare_comet.py [--data /work/shared/data/slocum/comet2019]
"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
ROOT = HERE.parent.parent
SEGMENTS = [("222-02-154", "nsb3"), ("222-02-156", "nsb3"), ("218-00-034", "spiral")]
MISSION = dict(SEGMENTS)
# the segment the trim is estimated on -> the segments flown with it (never the same one)
CALIBRATIONS = {"218-00-034": ("222-02-154", "222-02-156"), "222-02-154": ("222-02-156", "218-00-034"),
                "222-02-156": ("222-02-154",)}
# the held-out hindcast drawn for the README: both flights, real and simulated, in one PNG
README_PLOT = ("222-02-156", "222-02-154")      # (segment, trim from)


def side_by_side(pngs: list[Path], out: Path, title: str) -> None:
    """One PNG of the given plots next to each other, at their own aspect ratios."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    images = [plt.imread(p) for p in pngs]
    widths = [im.shape[1] / im.shape[0] for im in images]
    fig, axes = plt.subplots(1, len(images), figsize=(4.5 * sum(widths), 4.5),
                             gridspec_kw={"width_ratios": widths})
    for ax, im in zip(axes, images):
        ax.imshow(im)
        ax.axis("off")
    fig.suptitle(title)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--data", default="/work/shared/data/slocum/comet2019")
    args = p.parse_args()
    data = Path(args.data)
    sys.path.insert(0, str(ROOT))
    from glider_sim.cli.slocum import table_md
    results = {}

    def fly(seg, case, out, trim_from=None):
        mission = MISSION[seg]
        cmd = [sys.executable, "-m", "glider_sim.cli.main", "mission", "--slocum",
               str(data / mission / "missions" / f"{mission}.mi"), "--replay",
               str(data / "dbd" / f"comet-2019-{seg}.[de]bd"), "--case", case, "--out", str(out)]
        if trim_from:
            cmd += ["--trim-from", str(data / "dbd" / f"comet-2019-{trim_from}.[de]bd")]
        subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True)
        return json.loads((out / "comparison.json").read_text())

    with tempfile.TemporaryDirectory() as tmp:
        for calib, flown in CALIBRATIONS.items():
            for seg in flown:
                out = Path(tmp) / f"{seg}-{calib}"
                results[(seg, f"hindcast, trim from {calib}")] = fly(seg, "hindcast", out, calib)
                if (seg, calib) == README_PLOT:
                    side_by_side([out / "depth_profile.png", out / "plan_view.png"],
                                 HERE / f"hindcast_{seg}_trim_{calib}.png",
                                 f"comet {seg} ({MISSION[seg]}.mi), real (grey) and simulated (blue); "
                                 f"trim estimated on {calib}")
        for seg, mission in SEGMENTS:
            for case in ("hindcast", "forecast"):
                out = Path(tmp) / f"{seg}-{case}"
                results[(seg, case)] = fly(seg, case, out)
                if case == "hindcast":
                    for png in ("depth_profile.png", "plan_view.png"):
                        (HERE / f"{seg}_{png}").write_bytes((out / png).read_bytes())
    lines = ["# comet 2019: the missions flown on their real segments\n",
             "Written by scripts/compare_comet.py. Each cell: real / simulated.\n"]
    for case in ("hindcast", "forecast"):
        lines.append(f"\n## {case}\n")
        lines.append(table_md([(f"{seg} ({m})", results[(seg, case)]) for seg, m in SEGMENTS]))
    for calib, flown in CALIBRATIONS.items():
        case = f"hindcast, trim from {calib}"
        trim = results[(flown[0], case)]["trim"]
        lines.append(f"\n## {case} (held out)\n")
        lines.append(f"Trim estimated on {calib}: neutral volume {trim['neutral_volume_m3']:.6f} m³, K_D0 "
                     f"{trim['K_D0']:.3f}, battery neutral {trim['battery_neutral_position_m']:.5f} m.\n")
        lines.append(table_md([(f"{seg} ({MISSION[seg]})", results[(seg, case)]) for seg in flown]))
    lines.append("\n## start state read from each file\n")
    for seg, _ in SEGMENTS:
        st = results[(seg, "hindcast")]["start"]
        fc = results[(seg, "forecast")]["start"]
        lines.append(f"- {seg}: fix {st['lat']:.5f} N {st['lon']:.5f} E; sea current hindcast "
                     f"({st['current'][0]:.3f}, {st['current'][1]:.3f}) m/s, forecast "
                     f"({fc['current'][0]:.3f}, {fc['current'][1]:.3f}) m/s (east, north); glider's "
                     f"m_water_vx/vy ({st['water_v'][0]:.3f}, {st['water_v'][1]:.3f}); waypoint "
                     f"{st['initial_wpt']}; surfacing timer from " + ("the previous segment's trigger"
                     if st["cycle_start"] else "the file start (no earlier trigger)"))
    (HERE / "comparison.md").write_text("\n".join(lines) + "\n")
    (HERE / "comparison.json").write_text(json.dumps({f"{s} {c}": r for (s, c), r in results.items()},
                                                     indent=1, default=float))
    print((HERE / "comparison.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())

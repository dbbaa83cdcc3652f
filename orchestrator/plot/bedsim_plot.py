#!/usr/bin/python3
"""bedsim plot: PNG charts of a run directory (series.csv), or of several runs overlaid.

    bedsim_plot.py RUN_DIR [RUN_DIR ...] [--out DIR]

Writes into RUN_DIR/plots/ (or --out): temperatures.png (mean with +-1 std band, min, max),
surface.png (the bed seen from above: mean and maximum), heat_rates.png (wall conduction and
convection into the particles), orientation.png (fractions over time and averaged over the
run). With several runs the curves are overlaid, one line per run, with a legend, and
comparison.png shows each later run's difference from the first (the reference) over time:
mean, surface mean and maximum particle temperature and the gas pressure drop, with each
run's wall time (run.json) in the legend.
Runs with Debian's python3-matplotlib (/usr/bin/python3).
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_series(run):
    path = os.path.join(run, "series.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"bedsim plot: {path} has no rows yet")
    cols = {}
    for key in rows[0]:
        vals = []
        for r in rows:
            v = r.get(key, "")
            vals.append(float(v) if v not in ("", None) else float("nan"))
        cols[key] = vals
    return cols


def label_of(run):
    return os.path.basename(os.path.normpath(run))


def wall_seconds(run):
    """timings.wall_seconds of run.json, or None."""
    import json
    try:
        with open(os.path.join(run, "run.json")) as f:
            return float(json.load(f)["timings"]["wall_seconds"])
    except (OSError, KeyError, ValueError, TypeError):
        return None


def at_times(t_ref, t, v):
    """v(t) linearly interpolated at the times t_ref (NaN outside t)."""
    out = []
    j = 0
    for x in t_ref:
        while j + 1 < len(t) and t[j + 1] < x:
            j += 1
        if j + 1 < len(t) and t[j] <= x <= t[j + 1]:
            w = 0.0 if t[j + 1] == t[j] else (x - t[j]) / (t[j + 1] - t[j])
            out.append(v[j] + w * (v[j + 1] - v[j]))
        elif len(t) == 1 and x == t[0]:
            out.append(v[0])
        else:
            out.append(float("nan"))
    return out


def comparison(runs, series, out):
    """Differences of each later run from the first, against time (comparison.png)."""
    ref_name, ref = series[0]
    quantities = [("T_mean", "mean particle T (K)"), ("T_surface_mean", "surface mean T (K)"),
                  ("T_max", "maximum particle T (K)"), ("fluid_dp_inlet_outlet", "pressure drop (Pa)")]
    quantities = [(k, n) for k, n in quantities if k in ref and all(k in s for _, s in series)]
    if not quantities:
        return
    fig, axes = plt.subplots(len(quantities), 1, figsize=(7, 2.3 * len(quantities) + 0.6), sharex=True)
    if len(quantities) == 1:
        axes = [axes]
    walls = [wall_seconds(r) for r in runs]
    for ax, (key, name) in zip(axes, quantities):
        for k, ((run_name, s), wall) in enumerate(zip(series[1:], walls[1:]), start=1):
            other = at_times(ref["time"], s["time"], s[key])
            diff = [b - a for a, b in zip(ref[key], other)]
            label = f"{run_name} - {ref_name}"
            if wall is not None and walls[0] is not None:
                label += f" (wall {wall:.0f} s vs {walls[0]:.0f} s)"
            ax.plot(ref["time"], diff, color=f"C{k}", label=label)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"Difference from {ref_name}")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("time (s)")
    save(fig, out, "comparison.png")


def save(fig, out, name):
    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"bedsim plot: wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out")
    a = ap.parse_args()
    series = [(label_of(r), read_series(r)) for r in a.runs]
    out = a.out or os.path.join(a.runs[0], "plots")
    os.makedirs(out, exist_ok=True)
    many = len(series) > 1

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, s in series:
        t = s["time"]
        line, = ax.plot(t, s["T_mean"], label=f"{name}: mean" if many else "mean")
        lo = [m - d for m, d in zip(s["T_mean"], s["T_std"])]
        hi = [m + d for m, d in zip(s["T_mean"], s["T_std"])]
        ax.fill_between(t, lo, hi, color=line.get_color(), alpha=0.2,
                        label=None if many else "mean +- 1 std")
        ax.plot(t, s["T_min"], "--", color=line.get_color(), label=None if many else "min")
        ax.plot(t, s["T_max"], ":", color=line.get_color(), label=None if many else "max")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("particle temperature (K)")
    ax.set_title("Particle temperature")
    ax.grid(alpha=0.3)
    ax.legend()
    save(fig, out, "temperatures.png")

    if all("T_surface_mean" in s for _, s in series):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for name, s in series:
            line, = ax.plot(s["time"], s["T_surface_mean"], label=f"{name}: surface mean" if many else "surface mean")
            ax.plot(s["time"], s["T_surface_max"], "--", color=line.get_color(),
                    label=f"{name}: surface max" if many else "surface max")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("temperature seen from above (K)")
        ax.set_title("Bed surface (top view)")
        ax.grid(alpha=0.3)
        ax.legend()
        save(fig, out, "surface.png")

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, s in series:
        line, = ax.plot(s["time"], s["Q_conduction_wall"], label=f"{name}: wall conduction" if many else "wall conduction")
        ax.plot(s["time"], s["Q_convection"], "--", color=line.get_color(),
                label=f"{name}: convection" if many else "convection")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("heat rate into the particles (W)")
    ax.set_title("Heat rates")
    ax.grid(alpha=0.3)
    ax.legend()
    save(fig, out, "heat_rates.png")

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [2, 1]})
    bins = ["orient_0_30", "orient_30_60", "orient_60_90"]
    names = ["0-30 deg", "30-60 deg", "60-90 deg"]
    width = 0.8 / len(series)
    for k, (name, s) in enumerate(series):
        for b, n, style in zip(bins, names, ["-", "--", ":"]):
            ax1.plot(s["time"], s[b], style, label=f"{name}: {n}" if many else n,
                     color=f"C{k}" if many else None)
        means = [sum(s[b]) / len(s[b]) for b in bins]
        ax2.bar([i + k * width for i in range(3)], means, width, label=name)
    ax1.set_xlabel("time (s)")
    ax1.set_ylabel("fraction of particles")
    ax1.set_title("Angle of the particle axis to the vertical")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    ax2.set_xticks([i + 0.4 - width / 2 for i in range(3)])
    ax2.set_xticklabels(names)
    ax2.set_title("Averaged over the run")
    if many:
        ax2.legend(fontsize=8)
    save(fig, out, "orientation.png")
    if many:
        comparison(a.runs, series, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

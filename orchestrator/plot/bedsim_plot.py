#!/usr/bin/python3
"""bedsim plot: PNG charts of a run directory, of several runs overlaid, or of a sweep.

    bedsim_plot.py RUN_DIR [RUN_DIR ...] [--out DIR] [--times T1,T2,...] [--experiment CSV]
    bedsim_plot.py SWEEP_DIR [--out DIR]

From series.csv: temperatures.png (mean with +-1 std band, min, max), surface.png (the bed
seen from above: mean and maximum), heat_rates.png (wall conduction and convection into the
particles), orientation.png (fractions over time and averaged over the run).
From the particle snapshots (particles/*.vtp) at the chosen times (--times, default every
snapshot): profiles.png with profiles_axial.csv and profiles_radial.csv (mean particle
temperature in 20 height bins and in 8 equal-area rings about the bed's axis), and for a single
run bed_temperature_tT.png and bed_speed_tT.png (the bed seen from the side, whole and as a
central slice one particle length thick, coloured by particle temperature and by speed).
With several runs the curves are overlaid, one line per run, with a legend, and comparison.png
shows each later run's difference from the first over time, with each run's wall time.
A sweep directory (bedsim sweep; it holds sweep.json) is plotted per varied key into
SWEEP_DIR/plots/<key>/, its points overlaid with their labels.
--experiment CSV (two columns, time in s and temperature in K; a header line is skipped):
the deviation measure of MODEL.md 7.1, eps = (T_surface_mean - T_exp) / (T_exp(last) -
T_exp(0)) * 100 %, at the experiment's times inside the run (the simulated series interpolated
linearly there; the denominator is the experiment's whole rise); deviation.png, deviation.csv and
deviation.json (mean and maximum of |eps|).
--measures COL,COL (series.csv columns) adds speed_accuracy.png and speed_accuracy.csv: each
measure's relative error at the run's last row against the run's wall time, log axes, the
Pareto front marked; the reference is --reference-value COL=VALUE (analytic or experimental)
where given, else the run --reference names (default the costliest: the finest setting). For
a sweep the chart holds every point. COL:rise measures the error of COL against the reference's
change over its own run (its last row less its first): for temperatures, whose zero is
arbitrary, |T - T_ref| / |T_ref - T_ref(first row)| rather than a fraction of 300 K.
Runs with Debian's python3-matplotlib (/usr/bin/python3).
"""
import argparse
import csv
import json
import math
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

try:
    import tomllib
except ImportError:  # Python < 3.11: the profiles fall back to the particles' own extent
    tomllib = None


def fail(msg):
    raise SystemExit(f"bedsim plot: {msg}")


def read_series(run):
    path = os.path.join(run, "series.csv")
    if not os.path.exists(path):
        fail(f"{path} does not exist: not a run directory (bedsim run --out DIR writes one)")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail(f"{path} has no rows yet")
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


def save(fig, out, name):
    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"bedsim plot: wrote {path}")


# --- snapshots -------------------------------------------------------------------------------

def read_vtp(path):
    """The arrays of a bedsim particle snapshot (VTK XML PolyData, raw appended Float64 blocks
    with UInt64 sizes): {name: array of shape (n, components)}, the positions as 'Points'."""
    with open(path, "rb") as f:
        data = f.read()
    marker = data.find(b"<AppendedData")
    start = data.find(b"_", marker) + 1 if marker >= 0 else -1
    if start <= 0:
        fail(f"{path}: not a bedsim snapshot (no appended data)")
    header = data[:marker].decode("utf-8", "replace")
    arrays = {}
    for m in re.finditer(r'<DataArray type="(\w+)" Name="(\w+)"(?: NumberOfComponents="(\d+)")? '
                         r'format="appended" offset="(\d+)"', header):
        kind, name, comps, offset = m.group(1), m.group(2), int(m.group(3) or 1), int(m.group(4))
        if kind not in ("Float64", "Int64"):
            continue
        at = start + offset
        nbytes = int.from_bytes(data[at:at + 8], "little")
        values = np.frombuffer(data, dtype="<f8" if kind == "Float64" else "<i8", count=nbytes // 8,
                               offset=at + 8)
        arrays[name] = values.reshape(-1, comps) if comps > 1 else values
    for need in ("Points", "temperature", "speed", "orientation", "semi_axes"):
        if need not in arrays:
            fail(f"{path}: the snapshot has no '{need}' array")
    return arrays


def snapshots(run):
    """[(time, path)] from particles/particles.pvd, in time order."""
    pvd = os.path.join(run, "particles", "particles.pvd")
    if not os.path.exists(pvd):
        return []
    out = []
    with open(pvd) as f:
        for line in f:
            m = re.search(r'timestep="([^"]+)".*file="([^"]+)"', line)
            if m:
                out.append((float(m.group(1)), os.path.join(run, "particles", m.group(2))))
    return sorted(out)


def pick_snapshots(snaps, times):
    """The snapshot nearest each requested time (all, or 6 spread over the run, when None)."""
    if not snaps:
        return []
    if times is None:
        if len(snaps) <= 6:
            return snaps
        idx = sorted({round(k * (len(snaps) - 1) / 5) for k in range(6)})
        return [snaps[k] for k in idx]
    chosen = []
    for t in times:
        best = min(snaps, key=lambda s: abs(s[0] - t))
        if abs(best[0] - t) > 1e-6 * max(1.0, abs(t)):
            print(f"bedsim plot: no snapshot at t = {t:g} s; using the nearest, t = {best[0]:g} s")
        if best not in chosen:
            chosen.append(best)
    return chosen


def bed_geometry(run, points):
    """(x, y) of the bed's vertical axis and the largest radius about it: a cylindrical wall's
    axis, else the centre of the DEM domain in x and y; from case.resolved.toml."""
    centre = None
    radius = None
    path = os.path.join(run, "case.resolved.toml")
    if tomllib is not None and os.path.exists(path):
        with open(path, "rb") as f:
            case = tomllib.load(f)
        for wall in case.get("walls", {}).values():
            if wall.get("kind") == "cylinder":
                centre = (float(wall["point"][0]), float(wall["point"][1]))
                radius = float(wall["radius"])
                break
        dem = case.get("dem", {})
        if centre is None and "domain_lo" in dem and "domain_hi" in dem:
            lo, hi = dem["domain_lo"], dem["domain_hi"]
            centre = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]))
    if centre is None:
        centre = (float(points[:, 0].mean()), float(points[:, 1].mean()))
    r = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1])
    if radius is None:
        radius = float(r.max()) if len(r) else 1.0
    return centre, radius


def binned_mean(values, coord, edges):
    idx = np.clip(np.searchsorted(edges, coord, side="right") - 1, 0, len(edges) - 2)
    count = np.bincount(idx, minlength=len(edges) - 1)
    total = np.bincount(idx, weights=values, minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return count, mean


def profiles(runs, labels, times, out):
    """Axial and radial profiles of the mean particle temperature at the chosen snapshot times:
    profiles.png, profiles_axial.csv and profiles_radial.csv."""
    picked = []  # (label, run, [(t, arrays)])
    for run, label in zip(runs, labels):
        snaps = pick_snapshots(snapshots(run), times)
        if snaps:
            picked.append((label, run, [(t, read_vtp(p)) for t, p in snaps]))
    if not picked:
        print("bedsim plot: no particle snapshots: no profiles (run.snapshot_interval)")
        return
    z_top = max(float(a["Points"][:, 2].max()) for _, _, snaps in picked for _, a in snaps)
    z_bottom = min(0.0, min(float(a["Points"][:, 2].min()) for _, _, snaps in picked for _, a in snaps))
    z_edges = np.linspace(z_bottom, z_top + 1e-9, 21)
    rows_axial, rows_radial = [], []
    many = len(picked) > 1
    all_times = sorted({round(t, 9) for _, _, snaps in picked for t, _ in snaps})
    cols = len(all_times) if many else 1
    fig, axes = plt.subplots(2, cols, figsize=(max(7, 3.2 * cols), 7.5), squeeze=False)
    for k, (label, run, snaps) in enumerate(picked):
        for t, a in snaps:
            p, temp = a["Points"], a["temperature"]
            centre, radius = bed_geometry(run, p)
            r = np.hypot(p[:, 0] - centre[0], p[:, 1] - centre[1])
            r_edges = radius * np.sqrt(np.linspace(0.0, 1.0, 9))  # equal-area rings
            r_edges[-1] = max(r_edges[-1], float(r.max()) + 1e-12)
            cz, mz = binned_mean(temp, p[:, 2], z_edges)
            cr, mr = binned_mean(temp, r, r_edges)
            for i in range(len(cz)):
                rows_axial.append([label, t, z_edges[i], z_edges[i + 1], int(cz[i]), mz[i]])
            for i in range(len(cr)):
                rows_radial.append([label, t, r_edges[i], r_edges[i + 1], int(cr[i]), mr[i]])
            col = all_times.index(round(t, 9)) if many else 0
            colour = f"C{k}" if many else f"C{snaps.index((t, a)) % 10}"
            name = label if many else f"t = {t:g} s"
            zm = 0.5 * (z_edges[:-1] + z_edges[1:])
            rm = 0.5 * (r_edges[:-1] + r_edges[1:])
            axes[0][col].plot(mz, zm * 1e3, "o-", ms=3, color=colour, label=name)
            axes[1][col].plot(rm * 1e3, mr, "o-", ms=3, color=colour, label=name)
            if many:
                axes[0][col].set_title(f"t = {t:g} s", fontsize=9)
    for col in range(cols):
        axes[0][col].set_xlabel("mean particle temperature (K)")
        axes[0][col].set_ylabel("height (mm)")
        axes[1][col].set_xlabel("distance from the bed's axis (mm)")
        axes[1][col].set_ylabel("mean particle temperature (K)")
        for row in (0, 1):
            axes[row][col].grid(alpha=0.3)
            axes[row][col].ticklabel_format(useOffset=False)
    axes[0][0].legend(fontsize=7)
    if not many:
        axes[0][0].set_title("Axial profile (20 height bins)")
        axes[1][0].set_title("Radial profile (8 equal-area rings)")
    save(fig, out, "profiles.png")
    for name, rows, lo, hi in (("profiles_axial.csv", rows_axial, "z_lo", "z_hi"),
                               ("profiles_radial.csv", rows_radial, "r_lo", "r_hi")):
        path = os.path.join(out, name)
        with open(path, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["run", "time", lo, hi, "particles", "T_mean"])
            for row in rows:
                # The snapshot's time to 10 digits: in full, a sum of output intervals reads
                # 15.000000000000002.
                w.writerow([row[0], f"{row[1]:.10g}", f"{row[2]:.6g}", f"{row[3]:.6g}", row[4],
                            "" if math.isnan(row[5]) else f"{row[5]:.6f}"])
        print(f"bedsim plot: wrote {path}")


def rotation(q):
    """Rotation matrices (n, 3, 3) of unit quaternions (w, x, y, z)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


def silhouettes(a):
    """Outlines in the x-z plane of the particles seen along +y, each drawn as the cylinder of
    its semi-axes (radius max(a, b), half-length c; exact for flat ends and a round section):
    the hull of its two end discs, projected. Returns (n, 2k, 2) polygons."""
    p, semi = a["Points"], a["semi_axes"]
    u = rotation(a["orientation"])[:, :, 2]  # the body z axis
    radius = np.maximum(semi[:, 0], semi[:, 1])
    half = semi[:, 2]
    e = u[:, [0, 2]]  # the axis projected on the x-z plane
    length = np.linalg.norm(e, axis=1)
    safe = np.where(length > 1e-9, length, 1.0)
    e = np.where(length[:, None] > 1e-9, e / safe[:, None], np.array([1.0, 0.0]))
    f = np.stack([-e[:, 1], e[:, 0]], axis=1)
    depth = np.abs(u[:, 1])  # an end disc seen at an angle: an ellipse of semi-axes r, r |u_y|
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 7)
    centre = p[:, [0, 2]]
    tip = (half * length)[:, None] * e
    poly = []
    for sign in (1.0, -1.0):
        for th in theta:
            poly.append(centre + sign * tip + sign * (radius * depth * np.cos(th))[:, None] * e
                        + (radius * np.sin(th))[:, None] * f * sign)
    return np.stack(poly, axis=1)


def bed_images(run, times, out):
    """bed_temperature_tT.png and bed_speed_tT.png at the chosen snapshot times."""
    snaps = pick_snapshots(snapshots(run), times)
    if not snaps:
        return
    loaded = [(t, read_vtp(p)) for t, p in snaps]
    ranges = {
        "temperature": (min(float(a["temperature"].min()) for _, a in loaded),
                        max(float(a["temperature"].max()) for _, a in loaded)),
        "speed": (0.0, max(float(a["speed"].max()) for _, a in loaded)),
    }
    for key, (lo, hi) in ranges.items():
        if hi <= lo:
            ranges[key] = (lo - 0.5, lo + 0.5)
    for t, a in loaded:
        p = a["Points"]
        poly = silhouettes(a)
        y_centre = 0.5 * (p[:, 1].min() + p[:, 1].max())
        half_length = float(a["semi_axes"][:, 2].max())
        in_slice = np.abs(p[:, 1] - y_centre) < half_length
        order = np.argsort(-p[:, 1])  # far (large y) first, the near ones drawn over them
        x_lo, x_hi = poly[:, :, 0].min(), poly[:, :, 0].max()
        z_lo, z_hi = poly[:, :, 1].min(), poly[:, :, 1].max()
        aspect = (z_hi - z_lo) / max(x_hi - x_lo, 1e-9)
        for key, unit, cmap in (("temperature", "K", "inferno"), ("speed", "m/s", "viridis")):
            height = min(11.0, max(4.0, 2.6 * aspect + 1.2))
            fig, axes = plt.subplots(1, 2, figsize=(8.5, height))
            for ax, sel, title in ((axes[0], order, "whole bed, from the side"),
                                   (axes[1], order[in_slice[order]], "central slice, one particle length")):
                coll = PolyCollection(poly[sel] * 1e3, array=a[key][sel], cmap=cmap,
                                      edgecolors="face", linewidths=0.2)
                coll.set_clim(*ranges[key])
                ax.add_collection(coll)
                ax.set_xlim(x_lo * 1e3, x_hi * 1e3)
                ax.set_ylim(z_lo * 1e3, z_hi * 1e3)
                ax.set_aspect("equal")
                ax.set_xlabel("x (mm)")
                if ax is axes[0]:  # the panels share z: one label, clear of the first panel
                    ax.set_ylabel("z (mm)")
                ax.set_title(title, fontsize=9)
            fig.colorbar(coll, ax=axes, label=f"particle {key} ({unit})", shrink=0.8)
            fig.suptitle(f"{label_of(run)}, t = {t:g} s: particle {key}")
            path = os.path.join(out, f"bed_{key}_t{t:g}.png")
            fig.savefig(path, dpi=110)
            plt.close(fig)
            print(f"bedsim plot: wrote {path}")


# --- the experiment ----------------------------------------------------------------------------

def read_experiment(path):
    """(times, temperatures) of a CSV with time (s) and temperature (K) in its first two columns."""
    if not os.path.exists(path):
        fail(f"--experiment {path}: no such file")
    t, T = [], []
    with open(path, newline="") as f:
        for n, row in enumerate(csv.reader(f), start=1):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                t.append(float(row[0]))
                T.append(float(row[1]))
            except (ValueError, IndexError):
                if t:  # only a header before the data may be skipped
                    fail(f"--experiment {path}:{n}: expected two numbers (time in s, temperature "
                         f"in K), found {','.join(row)!r}")
    if len(t) < 2:
        fail(f"--experiment {path}: fewer than two rows of time (s) and temperature (K)")
    if any(b <= a for a, b in zip(t, t[1:])):
        fail(f"--experiment {path}: the times must increase")
    return t, T


def deviation(run, series, path, out):
    """MODEL.md 7.1's deviation of the surface mean temperature from an experimental series."""
    t_exp, T_exp = read_experiment(path)
    t_sim = series["time"]
    # The experiment's whole rise, from t = 0 (its first row if it starts later) to its last row
    # (MODEL.md 7.1: T_exp at 60 s minus T_exp at 0), whatever part of it the run covers.
    end = t_exp[-1]
    T0 = at_times([0.0], t_exp, T_exp)[0]
    if math.isnan(T0):
        T0 = T_exp[0]
    T1 = T_exp[-1]
    rise = T1 - T0
    if not rise or math.isnan(rise):
        fail(f"--experiment {path}: the experimental temperature does not rise between t = 0 and "
             f"t = {end:g} s: the deviation measure divides by that rise")
    sim = at_times(t_exp, t_sim, series["T_surface_mean"])
    rows = [(t, Te, Ts, (Ts - Te) / rise * 100.0)
            for t, Te, Ts in zip(t_exp, T_exp, sim) if not math.isnan(Ts)]
    if not rows:
        fail(f"--experiment {path}: no experimental time lies inside the run (0 to {t_sim[-1]:g} s)")
    eps = [abs(r[3]) for r in rows]
    worst = max(range(len(rows)), key=lambda i: eps[i])
    summary = {"experiment": os.path.abspath(path), "points": len(rows),
               "points_outside_run": len(t_exp) - len(rows), "T_exp_0": T0, "T_exp_end": T1,
               "t_end": end, "mean_abs_eps_percent": sum(eps) / len(eps),
               "max_abs_eps_percent": eps[worst], "max_at_time": rows[worst][0]}
    with open(os.path.join(out, "deviation.csv"), "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["time", "T_exp", "T_surface_mean", "eps_percent"])
        for r in rows:
            w.writerow([f"{r[0]:.6g}", f"{r[1]:.6f}", f"{r[2]:.6f}", f"{r[3]:.6f}"])
    with open(os.path.join(out, "deviation.json"), "w") as f:
        json.dump(summary, f, indent=2)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax1.plot(t_sim, series["T_surface_mean"], label="simulated surface mean")
    ax1.plot(t_exp, T_exp, "ko", ms=3, label="experiment")
    ax1.set_ylabel("temperature (K)")
    ax1.legend()
    ax1.grid(alpha=0.3)
    ax2.plot([r[0] for r in rows], [r[3] for r in rows], "o-", ms=3)
    ax2.axhline(0.0, color="0.5", lw=0.8)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("eps (%)")
    ax2.set_title(f"mean |eps| {summary['mean_abs_eps_percent']:.2f} %, max |eps| "
                  f"{summary['max_abs_eps_percent']:.2f} % at t = {summary['max_at_time']:g} s",
                  fontsize=9)
    ax2.grid(alpha=0.3)
    save(fig, out, "deviation.png")
    print(f"bedsim plot: deviation from {path}: mean |eps| {summary['mean_abs_eps_percent']:.3f} %, "
          f"max |eps| {summary['max_abs_eps_percent']:.3f} % at t = {summary['max_at_time']:g} s "
          f"({len(rows)} points)")


# --- the series charts -------------------------------------------------------------------------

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


def pareto_front(costs, errors):
    """Indices of the points no other point beats in both cost and error (lower is better),
    in increasing cost."""
    order = sorted(range(len(costs)), key=lambda k: (costs[k], errors[k]))
    front, best = [], math.inf
    for k in order:
        if errors[k] < best:
            front.append(k)
            best = errors[k]
    return front


def speed_accuracy(runs, labels, measures, reference, ref_values, out):
    """Error against cost (speed_accuracy.png, speed_accuracy.csv): per measure (a series.csv
    column, at the run's last row) the relative error |m - m_ref| / |m_ref| (log axis) against
    the run's wall time (log axis where the costs span a factor 10 or more, else linear), the
    Pareto front marked. m_ref: --reference-value COL=VALUE (an analytic or experimental value)
    where given, else the reference run's value (--reference LABEL; default the costliest run,
    the finest setting)."""
    # "COL:rise": the error against the reference's change over its run, not its value.
    column = {}
    for m in measures:
        col, _, how = m.partition(":")
        if how not in ("", "rise"):
            fail(f"--measures {m}: the only suffix is :rise (the error against the reference's "
                 f"change over its run)")
        column[m] = col
    rows = []
    for run, label in zip(runs, labels):
        s = read_series(run)
        wall = wall_seconds(run)
        if wall is None:
            print(f"bedsim plot: {label}: no wall time in run.json: left out of the speed-accuracy chart")
            continue
        missing = sorted({column[m] for m in measures if column[m] not in s})
        if missing:
            fail(f"{run}/series.csv has no column {', '.join(missing)} (--measures names series.csv columns)")
        rows.append({"label": label, "wall": wall, "values": {m: s[column[m]][-1] for m in measures},
                     "first": {m: s[column[m]][0] for m in measures}})
    if not rows:
        fail("no run has a wall time yet: nothing to chart against cost")
    labels_present = [r["label"] for r in rows]
    if reference is not None and reference not in labels_present:
        fail(f"--reference {reference}: no such run here (runs: {', '.join(labels_present)})")
    ref_row = (next(r for r in rows if r["label"] == reference) if reference is not None
               else max(rows, key=lambda r: r["wall"]))
    refs, ref_names, scales = {}, {}, {}
    for m in measures:
        c = column[m]
        if c in ref_values:
            refs[m], ref_names[m] = ref_values[c], f"{c} = {ref_values[c]:g} (given)"
        else:
            refs[m], ref_names[m] = ref_row["values"][m], f"{ref_row['label']} ({c} = {ref_row['values'][m]:.6g})"
        if m != c:
            scales[m] = abs(refs[m] - ref_row["first"][m])
            ref_names[m] += f", against its rise {scales[m]:.6g}"
        else:
            scales[m] = abs(refs[m])
    for r in rows:
        r["errors"] = {}
        for m in measures:
            r["errors"][m] = abs(r["values"][m] - refs[m]) / (scales[m] if scales[m] != 0 else 1.0)
    ncols = min(2, len(measures))
    nrows = (len(measures) + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.0 * ncols, 4.6 * nrows), squeeze=False)
    for ax in axes.flat[len(measures):]:
        ax.set_visible(False)
    fronts = {}
    for ax, m in zip(axes.flat, measures):
        pts = [r for r in rows if not (r is ref_row and column[m] not in ref_values)]
        costs = [r["wall"] for r in pts]
        errs = [r["errors"][m] for r in pts]
        # A zero error has no place on a log axis: it is drawn at the axis floor, open marker.
        positive = [e for e in errs if e > 0]
        floor = min(positive) / 10 if positive else 1e-6
        front = pareto_front(costs, errs) if pts else []
        fronts[m] = {pts[k]["label"] for k in front}
        # Costs within a factor 10 of each other (a sweep of one knob) on a linear axis: a log
        # axis there has no decade to label and labels its minor ticks, which overlap.
        lo_cost, hi_cost = (min(costs), max(costs)) if costs else (1.0, 1.0)
        linear = bool(costs) and hi_cost < 10.0 * lo_cost
        middle = 0.5 * (lo_cost + hi_cost) if linear else math.sqrt(lo_cost * hi_cost)
        for k, r in enumerate(pts):
            on = k in front
            ax.scatter([costs[k]], [max(errs[k], floor)], s=60 if on else 28,
                       color="C3" if on else "C0", marker="o" if errs[k] > 0 else "v", zorder=3)
            # Labels of the costlier half to the left of their points: to the right they would
            # run past the axes into the next chart.
            left = len(costs) > 1 and costs[k] > middle
            ax.annotate(r["label"], (costs[k], max(errs[k], floor)), fontsize=7,
                        xytext=(-4, 3) if left else (4, 3), textcoords="offset points",
                        ha="right" if left else "left")
        if any(e == 0 for e in errs):
            ax.text(0.02, 0.02, "\u25bc: equal to the reference (drawn at the floor)",
                    transform=ax.transAxes, fontsize=7, color="0.3")
        if front:
            # Named in the title, not in a legend: a legend inside the axes can cover the
            # points' labels (matplotlib places it without regard to the annotations).
            ax.step([costs[k] for k in front], [max(errs[k], floor) for k in front], where="post",
                    color="C3", lw=1.2)
        if linear:
            ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter(useOffset=False))
        else:
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel(f"error of {column[m]} relative to the reference's rise" if m != column[m]
                      else f"relative error of {m}")
        front_note = "\nred, stepped: the Pareto front" if front else ""
        ax.set_title(f"{m}\nreference: {ref_names[m]}{front_note}", fontsize=8)
        ax.grid(alpha=0.3, which="both")
    save(fig, out, "speed_accuracy.png")
    path = os.path.join(out, "speed_accuracy.csv")
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["run", "wall_seconds"] + measures + [f"error_{m}" for m in measures] +
                   [f"pareto_{m}" for m in measures])
        for r in sorted(rows, key=lambda r: r["wall"]):
            w.writerow([r["label"], f"{r['wall']:.6g}"] + [f"{r['values'][m]:.10g}" for m in measures] +
                       [f"{r['errors'][m]:.6g}" for m in measures] +
                       [int(r["label"] in fronts[m]) for m in measures])
    print(f"bedsim plot: wrote {path}")


def series_charts(series, out):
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
    ax.set_title("Particle temperature" + (" (dashed: min, dotted: max)" if many else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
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
        ax.legend(fontsize=8)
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
    ax.legend(fontsize=8)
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
    ax1.legend(fontsize=7)
    ax2.set_xticks([i + 0.4 - width / 2 for i in range(3)])
    ax2.set_xticklabels(names)
    ax2.set_title("Averaged over the run")
    if many:
        ax2.legend(fontsize=7)
    save(fig, out, "orientation.png")


def plot_runs(runs, labels, out, times, experiment, images):
    os.makedirs(out, exist_ok=True)
    series = [(label, read_series(r)) for r, label in zip(runs, labels)]
    series_charts(series, out)
    if len(series) > 1:
        comparison(runs, series, out)
    profiles(runs, labels, times, out)
    if images and len(runs) == 1:
        bed_images(runs[0], times, out)
    if experiment:
        if len(runs) > 1:
            fail("--experiment compares one run with the experiment: give one run directory")
        deviation(runs[0], series[0][1], experiment, out)


def plot_sweep(sweep_dir, out, times, accuracy=None):
    with open(os.path.join(sweep_dir, "sweep.json")) as f:
        sweep = json.load(f)
    out = out or os.path.join(sweep_dir, "plots")
    wrote = 0
    every_run, every_label = [], []
    for group in sweep["groups"]:
        runs, labels, missing = [], [], []
        for point in group["points"]:
            run = os.path.join(sweep_dir, point["dir"])
            if os.path.exists(os.path.join(run, "series.csv")):
                runs.append(run)
                labels.append(point["label"])
                if run not in every_run:
                    every_run.append(run)
                    every_label.append(point["dir"])
            else:
                missing.append(point["dir"])
        if missing:
            print(f"bedsim plot: {group['name']}: not run yet: {', '.join(missing)}")
        if runs:
            plot_runs(runs, labels, os.path.join(out, re.sub(r"[^A-Za-z0-9_.=-]", "_", group["name"])),
                      times, None, False)
            wrote += 1
    if not wrote:
        fail(f"{sweep_dir}: none of the sweep's points has results yet")
    if accuracy:
        os.makedirs(out, exist_ok=True)
        speed_accuracy(every_run, every_label, *accuracy, out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out")
    ap.add_argument("--times", help="snapshot times for the profiles and images, s (T1,T2,...)")
    ap.add_argument("--experiment", help="CSV of time (s) and temperature (K) to compare the "
                                         "surface mean temperature with")
    ap.add_argument("--no-images", action="store_true", help="skip the bed images")
    ap.add_argument("--measures", help="series.csv columns for the speed-accuracy chart (A,B,...)")
    ap.add_argument("--reference", help="the run (directory name; a sweep: point directory) whose "
                                        "values are the reference (default: the costliest run)")
    ap.add_argument("--reference-value", action="append", default=[],
                    help="COL=VALUE: an analytic or experimental reference for a measure")
    a = ap.parse_args()
    accuracy = None
    if a.reference or a.reference_value:
        if not a.measures:
            fail("--reference and --reference-value go with --measures COL,COL,...")
    if a.measures:
        measures = [m.strip() for m in a.measures.split(",") if m.strip()]
        ref_values = {}
        for item in a.reference_value:
            key, sep, value = item.partition("=")
            try:
                ref_values[key.strip()] = float(value)
            except ValueError:
                sep = ""
            if not sep:
                fail(f"--reference-value {item}: expected COL=VALUE, e.g. fluid_dp_inlet_outlet=1234.5")
            if key.strip() not in measures:
                fail(f"--reference-value {item}: {key.strip()} is not one of --measures {a.measures}")
        accuracy = (measures, a.reference, ref_values)
    times = None
    if a.times:
        try:
            times = [float(x) for x in a.times.split(",")]
        except ValueError:
            fail(f"--times {a.times}: expected times in s separated by commas, e.g. 5,10,15,20")
    for r in a.runs:
        if not os.path.isdir(r):
            fail(f"{r}: not a directory")
    if len(a.runs) == 1 and os.path.exists(os.path.join(a.runs[0], "sweep.json")):
        if a.experiment:
            fail("--experiment compares one run with the experiment: give a point's directory")
        plot_sweep(a.runs[0], a.out, times, accuracy)
        return 0
    out = a.out or os.path.join(a.runs[0], "plots")
    labels = [label_of(r) for r in a.runs]
    # Runs of two sweeps share names (base, ...): those are labelled sweep/point.
    labels = [os.path.join(label_of(os.path.dirname(os.path.normpath(r))), l)
              if labels.count(l) > 1 else l for r, l in zip(a.runs, labels)]
    plot_runs(a.runs, labels, out, times, a.experiment, not a.no_images)
    if accuracy:
        speed_accuracy(a.runs, labels, *accuracy, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

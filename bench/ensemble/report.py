#!/usr/bin/env python3
"""The paper's oedometer results over an ensemble: report and figures (issue 15).

Usage: python3 bench/ensemble/report.py OUT_DIR RUN_DIR [RUN_DIR ...]

Reads every job of bench/ensemble/run.py in the RUN_DIRs: depositions
(NAME.ndjson with a deposition summary) and oedometers (an oedometer summary,
or, while one still runs, its history so far, marked "running"). Writes
OUT_DIR/report.md and the SVG figures:
  fig5_density_friction.svg  n against deposition friction (mean +- sd over seeds)
  fig7_stress_strain.svg     axial stress against eps_a: members, mean, band
  fig8_breakage.svg          broken-cluster fraction d, with the paper's rate-2 line
  fig9_void_ratios.svg       e and e* against eps_a, beside Eq. 3.3
  fig_inertial_number.svg    I against eps_a, with the paper's 1e-4 and the 1e-3 limit
and, where RUN_DIR/inspect/ holds `dem inspect` records of an oedometer's
checkpoints (bench/ensemble/inspect.sh), a table of what carries the load.

A RUN_DIR may be a folder of thinned copies of finished members
(bench/ensemble/archive.py, e.g. docs/validation/ensemble/members), read like
a live one. It may also hold recorded.json: members whose runs are gone and
whose numbers survive only in an earlier report, as a list of objects with
"name", "source" (where the numbers were read) and any of the member-row keys
(stress_0.3, stress_e094, rate, d_50, ... in SI units). They count in the
tables, marked "recorded", and cannot be drawn (no curves).

Means are over members (depositions of different seeds); "sd" is the sample
standard deviation (n - 1). The paper's curves are not digitised: what is
compared with numbers is Table 1 (n, e, e*), the rate of 2 on [15 %, 40 %], the
18.17 MPa at eps_a = 60 % (Fig. 6b, 1926 shells; the paper finds the curves of
all sizes alike, Fig. 7), "all broken" past 50 %, and I ~ 1e-4. Python 3
standard library only; the plotting helpers are bench/sample6/report.py's.
"""

import json
import math
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "sample6"))
import report as s6  # noqa: E402  (bench/sample6/report.py: reading, fits, SVG panels)

PAPER_N6 = 158800          # Table 1, sample 6 (11 x 13.5 cm, 203 shells)
PAPER_E6, PAPER_ESTAR6 = 2.538, 0.632
PAPER_N_FIG5 = 157840      # section 3.1: n at mu ~ 0.08 for 333 clusters (the experiment's)
PAPER_MU = 0.08
PAPER_STRESS_60 = 18.17e6  # Pa, Fig. 6b
E_AT_60 = 0.94             # the paper's sample-6 e at eps_a = 0.6: (1 + 2.538) / e^0.6 - 1
E1_AT_60 = 0.879           # sample 1's (1926 shells, e0 = 2.423: the 18.17 MPa's own sample) e at 0.6
STRAINS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
# Stresses (Pa) at which the void ratio is read: the inverse view of the stress
# at equal e. Near the end the curve is so steep (about a factor 3 per 0.05 of
# strain) that a small shift of the crushed packing's jamming density is a
# large factor in stress; e at equal stress measures that shift directly.
STRESSES = (1e6, 3e6, 5e6, 10e6, PAPER_STRESS_60)
WINDOW = 0.01              # stresses are means over eps_a +- WINDOW (the curve is a series of collapses)


def mean_sd(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return None, None, 0
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else None
    return m, sd, len(v)


def pm(values, digits=4, scale=1.0, unit=""):
    m, sd, n = mean_sd(values)
    if m is None:
        return "–"
    text = s6.fmt(m * scale, digits)
    if sd is not None:
        text += " ± " + s6.fmt(sd * scale, 2 if abs(sd * scale) < 1e4 else digits)
    return text + (" " + unit if unit else "") + (" (n=%d)" % n if n else "")


def read_job(run_dir, name):
    run = s6.read_ndjson(os.path.join(run_dir, name + ".ndjson"))
    run["name"] = name
    run["dir"] = run_dir
    run["spec"] = s6.read_json(os.path.join(run_dir, name + ".spec.json")) or {}
    run["failed"] = os.path.exists(os.path.join(run_dir, name + ".failed"))
    run["running"] = run["summary"] is None and not run["failed"]
    return run


# The member-row keys a recorded member may give (oedometer_row's).
RECORDED_KEYS = (["e0", "eps_max", "steps", "wall", "rate", "rate_r2", "d_50", "d_60",
                  "eps_all_broken", "I_median", "I_p90", "I_frac_above_1e3", "I_median_late",
                  "E0", "eq33_dev_measured_d", "eq33_dev_linear_d", "eps_e094", "stress_e094",
                  "eps_e0879", "stress_e0879", "deposition_n"]
                 + ["stress_%g" % x for x in STRAINS])


def recorded_rows(run_dirs):
    """The members of RUN_DIR/recorded.json (see the module's text)."""
    rows = []
    for d in run_dirs:
        path = os.path.join(d, "recorded.json")
        if not os.path.exists(path):
            continue
        with open(path, encoding="utf-8") as f:
            entries = json.load(f)
        for i, e in enumerate(entries):
            for key in ("name", "source"):
                if key not in e:
                    sys.exit("report.py: %s: member %d has no %r" % (path, i, key))
            unknown = sorted(set(e) - set(RECORDED_KEYS) - {"name", "source"})
            if unknown:
                sys.exit("report.py: %s: %s: unknown keys %s (known: %s)"
                         % (path, e["name"], ", ".join(unknown), ", ".join(RECORDED_KEYS)))
            row = {k: None for k in RECORDED_KEYS}
            row.update({k: v for k, v in e.items()})
            row.update({"recorded": True, "running": False, "failed": False, "curves": None,
                        "summary": {}, "deposition": {"n": e.get("deposition_n")}})
            rows.append(row)
    return rows


def jobs(run_dirs):
    """Every job of the RUN_DIRs; a name in more than one (an archived member and
    its live run folder) is read from the first RUN_DIR that has it."""
    out, seen = [], set()
    for d in run_dirs:
        for f in sorted(os.listdir(d)):
            if f.endswith(".ndjson") and f[:-len(".ndjson")] not in seen:
                seen.add(f[:-len(".ndjson")])
                out.append(read_job(d, f[:-len(".ndjson")]))
    return out


# What an ensemble member runs with: the paper's oedometer (friction 0.30, plate at
# 0.05 m/s) and the engine's defaults. contact.max_overlap only moves where a run
# stops on a deep overlap, not its trajectory.
PAPER_OEDOMETER = {"friction": 0.3, "plate_velocity": 0.05}
TRAJECTORY_NEUTRAL = {("contact", "max_overlap")}


def variant_of(spec):
    """None for a member of the paper's protocol; else what its spec changes, in words
    (a screen or a hypothesis run: reported apart, never averaged with the members)."""
    parts = []
    oed = spec.get("oedometer", {})
    for key, paper in PAPER_OEDOMETER.items():
        if key in oed and oed[key] != paper:
            parts.append("oedometer.%s %g" % (key, oed[key]))
    for group in ("contact", "bond", "time", "shell", "gravity"):
        value = spec.get(group)
        if isinstance(value, dict):
            parts += ["%s.%s %s" % (group, k, json.dumps(v)) for k, v in sorted(value.items())
                      if (group, k) not in TRAJECTORY_NEUTRAL]
        elif value is not None:
            parts.append("%s %s" % (group, json.dumps(value)))
    return ", ".join(parts) or None


# Engines before 6289c78 had no deposition.wall_friction: their depositions ran
# with contact.wall_friction (default 0.3) against the walls.
OLD_WALL_ENGINES = ("f759fd1", "61eba86")


def engine_of(run):
    try:
        with open(os.path.join(run["dir"], run["name"] + ".log"), encoding="utf-8", errors="replace") as f:
            m = re.search(r"\(git ([0-9a-f]+)", f.readline())
            return m.group(1) if m else None
    except OSError:
        return None


def friction_of(run):
    return run["spec"].get("deposition", {}).get("friction")


def wall_friction_of(run):
    """The wall friction the deposition ran with."""
    d = run["spec"].get("deposition", {})
    if engine_of(run) in OLD_WALL_ENGINES:
        return run["spec"].get("contact", {}).get("wall_friction", 0.3)
    return d.get("wall_friction", d.get("friction"))


def fall_top(run):
    """The highest skin point at the end of the fall, before the seating plate (m)."""
    top = None
    for r in run["history"]:
        if r.get("plate_height") is None:
            top = r.get("packing_height")
        else:
            break
    return top


def window_mean(points, x, half=WINDOW):
    vals = [y for xx, y in points if abs(xx - x) <= half]
    return sum(vals) / len(vals) if vals else None


def resample(points, grid):
    """Linear interpolation of a (x, y) curve with increasing x on grid (None outside)."""
    out, k = [], 0
    for g in grid:
        while k + 1 < len(points) and points[k + 1][0] < g:
            k += 1
        if k + 1 >= len(points) or points[k][0] > g:
            out.append(None)
            continue
        (x0, y0), (x1, y1) = points[k], points[k + 1]
        out.append(y0 if x1 == x0 else y0 + (y1 - y0) * (g - x0) / (x1 - x0))
    return out


def band(curves, grid):
    """Mean and sd per grid point over the curves that reach it (at least 2)."""
    cols = [resample(c, grid) for c in curves]
    mean, lo, hi = [], [], []
    for i in range(len(grid)):
        vals = [c[i] for c in cols if c[i] is not None]
        if len(vals) < 2:
            mean.append(None)
            lo.append(None)
            hi.append(None)
            continue
        m, sd, _ = mean_sd(vals)
        mean.append(m)
        lo.append(m - sd)
        hi.append(m + sd)
    return mean, lo, hi


def stress_crossing(stress, e_curve, sigma):
    """The first strain where the stress, averaged over eps_a +- WINDOW, reaches
    sigma (Pa), and e there; (None, None) when the curve never does or does only
    inside its last window (where the average is one-sided)."""
    if not stress or not e_curve:
        return None, None
    last = stress[-1][0]
    # The window [x - WINDOW, x + WINDOW] slides along the (increasing) strains:
    # one pass, the same means as window_mean's.
    lo = hi = 0
    total = 0.0
    for x, _ in stress:
        if x > last - WINDOW:
            break
        while hi < len(stress) and stress[hi][0] - x <= WINDOW:
            total += stress[hi][1]
            hi += 1
        while x - stress[lo][0] > WINDOW:
            total -= stress[lo][1]
            lo += 1
        if total / (hi - lo) >= sigma:
            return x, s6.interp_at(e_curve, x)
    return None, None


def monotone(points):
    """Keeps the points of strictly increasing x (the strain of a compression grows;
    a resumed run's repeated rows are already removed)."""
    out = []
    for p in points:
        if not out or p[0] > out[-1][0]:
            out.append(p)
    return out


# --------------------------------------------------------------------------
# Depositions

def deposition_row(run):
    s = run["summary"] or {}
    return {
        "name": run["name"], "mu": friction_of(run),
        "wall_mu": wall_friction_of(run),
        "seed": run["spec"].get("seed"),
        "n": s.get("number_density"), "e": s.get("void_ratio"), "estar": s.get("void_ratio_star"),
        "h0": s.get("initial_height"),
        "top": fall_top(run),
        "n_top": (s["shells"] / (math.pi * (0.5 * s["mould_diameter"]) ** 2 * fall_top(run))
                  if s and fall_top(run) else None),
        "at_rest": s.get("at_rest"), "plate_stress": s.get("plate_stress"),
        "time": s.get("time"), "seating_time": s.get("seating_time"),
        "wall": s.get("wall_time_s"), "steps": s.get("steps"),
        "running": run["running"], "failed": run["failed"],
    }


def fig5(path, deps):
    by_mu = {}
    for d in deps:
        if d["n"] is not None and d["wall_mu"] == d["mu"]:
            by_mu.setdefault(d["mu"], []).append(d)
    mus = sorted(by_mu)
    series = []
    # every member, small marks
    xs, ys = [], []
    for mu in mus:
        for d in by_mu[mu]:
            xs += [mu - 0.002, mu + 0.002, None]
            ys += [d["n"], d["n"], None]
    series.append({"x": xs, "y": ys, "label": "each deposition (seated h0, wall friction = mu)",
                   "color": "#999999", "width": 3})
    # mean and error bars
    mx, my, ex, ey = [], [], [], []
    for mu in mus:
        m, sd, _ = mean_sd([d["n"] for d in by_mu[mu]])
        mx.append(mu)
        my.append(m)
        if sd is not None:
            ex += [mu, mu, None, mu - 0.006, mu + 0.006, None, mu - 0.006, mu + 0.006, None]
            ey += [m - sd, m + sd, None, m - sd, m - sd, None, m + sd, m + sd, None]
    series.append({"x": mx, "y": my, "label": "mean over seeds", "color": "#2166ac"})
    series.append({"x": ex, "y": ey, "label": "± 1 sd", "color": "#2166ac", "width": 1.2})
    # the highest-point definition, for comparison
    tx, ty = [], []
    for mu in mus:
        m, _, _ = mean_sd([d["n_top"] for d in by_mu[mu]])
        tx.append(mu)
        ty.append(m)
    series.append({"x": tx, "y": ty, "label": "mean, h0 = highest skin point", "color": "#e08214",
                   "dash": "5,3"})
    # protocol variants (wall friction)
    vx, vy = [], []
    for d in deps:
        if d["n"] is not None and d["wall_mu"] != d["mu"]:
            vx += [d["mu"] - 0.003, d["mu"] + 0.003, None]
            vy += [d["n"], d["n"], None]
    if vx:
        series.append({"x": vx, "y": vy, "label": "wall friction 0.3 (protocol variant)", "color": "#b2182b",
                       "width": 3})
    px = [PAPER_MU - 0.004, PAPER_MU + 0.004, None, PAPER_MU, PAPER_MU]
    py = [PAPER_N_FIG5, PAPER_N_FIG5, None, PAPER_N_FIG5 - 400, PAPER_N_FIG5 + 400]
    series.append({"x": px, "y": py, "label": "paper, 333 shells, mu ~ 0.08", "color": "#1b7837", "width": 2.5})
    s6.svg_figure(path, [dict(series=series, xlabel="deposition friction mu (-)",
                              ylabel="number density n (shells / m^3)",
                              title="Fig. 5 anew: n against friction, sample-6 mould (203 shells, D = 11 cm)",
                              hlines=[(PAPER_N6, "Table 1, sample 6: 158,800", "#1b7837", "6,3"),
                                      (PAPER_N6 * 0.98, "-2 %", "#999999", "2,3"),
                                      (PAPER_N6 * 1.02, "+2 %", "#999999", "2,3")])])


# --------------------------------------------------------------------------
# Oedometers

def oedometer_curves(run):
    h = run["history"]
    eps = s6.col(h, "axial_strain")
    return {
        "stress": monotone(s6.pairs(eps, s6.col(h, "axial_stress"))),
        "bottom": monotone(s6.pairs(eps, s6.col(h, "bottom_stress"))),
        "d": monotone(s6.pairs(eps, s6.col(h, "clusters_broken_fraction"))),
        "bonds": monotone(s6.pairs(eps, s6.col(h, "bonds_broken_fraction"))),
        "e": monotone(s6.pairs(eps, s6.col(h, "void_ratio"))),
        "estar": monotone(s6.pairs(eps, s6.col(h, "void_ratio_star"))),
        "I": monotone(s6.pairs(eps, s6.col(h, "inertial_number"))),
    }


def oedometer_row(run, deps_by_name):
    c = oedometer_curves(run)
    s = run["summary"] or {}
    sample = run["spec"].get("oedometer", {}).get("sample", {}).get("file", "")
    dep = deps_by_name.get(os.path.basename(os.path.dirname(sample)))
    eps_max = c["e"][-1][0] if c["e"] else None
    row = {"name": run["name"], "running": run["running"], "failed": run["failed"],
           "variant": variant_of(run["spec"]),
           "eps_max": eps_max, "curves": c, "summary": s, "deposition": dep,
           "wall": s.get("wall_time_s"), "steps": s.get("steps")}
    e0 = s.get("e0")
    if e0 is None and c["e"]:
        e0 = (1 + c["e"][0][1]) * math.exp(c["e"][0][0]) - 1
    row["e0"] = e0
    for x in STRAINS:
        row["stress_%g" % x] = window_mean(c["stress"], x) if eps_max and eps_max >= x + WINDOW else None
    # the stress at e = 0.94 (sample 6's e at 60 %) and at e = 0.879 (sample 1's)
    for key, e_target in (("e094", E_AT_60), ("e0879", E1_AT_60)):
        e_cross = next((x for x, e in c["e"] if e <= e_target), None)
        row["eps_" + key] = e_cross
        row["stress_" + key] = (window_mean(c["stress"], e_cross)
                                if e_cross is not None and eps_max >= e_cross + WINDOW else None)
    for sig in STRESSES:
        eps_s, e_s = stress_crossing(c["stress"], c["e"], sig)
        row["eps_at_%g" % sig], row["e_at_%g" % sig] = eps_s, e_s
    fit = s6.linfit([(x, d) for x, d in c["d"] if 0.15 <= x <= 0.40]) if eps_max and eps_max >= 0.40 else None
    row["rate"] = fit[0] if fit else None
    row["rate_r2"] = fit[2] if fit else None
    row["d_50"] = s6.interp_at(c["d"], 0.5) if eps_max and eps_max >= 0.5 else None
    row["d_60"] = s6.interp_at(c["d"], 0.6) if eps_max and eps_max >= 0.6 else None
    row["eps_all_broken"] = next((x for x, d in c["d"] if d >= 0.999), None)
    iv = [y for x, y in c["I"] if y is not None and y > 0]
    iv.sort()
    row["I_median"] = s6.median(iv)
    row["I_p90"] = iv[int(0.9 * (len(iv) - 1))] if iv else None
    row["I_frac_above_1e3"] = (sum(1 for y in iv if y > 1e-3) / len(iv)) if iv else None
    # I past 20 % strain, where the stress is established
    iv2 = sorted(y for x, y in c["I"] if y is not None and y > 0 and x >= 0.2)
    row["I_median_late"] = s6.median(iv2)
    # e* against Eq. 3.3 with the measured d and with d = 2 eps_a
    E0 = s.get("E0")
    if E0 is None:
        E0 = s6.E0_CLUSTER
    dev_meas, dev_lin = 0.0, 0.0
    dmap = dict(c["d"])
    for x, es in c["estar"]:
        if e0 is None or x not in dmap:
            continue
        e = (1 + e0) * math.exp(-x) - 1
        for d, key in ((dmap[x], "m"), (min(1.0, 2 * x), "l")):
            pred = (e - (1 - d) * E0) / (1 + (1 - d) * E0)
            if key == "m":
                dev_meas = max(dev_meas, abs(pred - es))
            else:
                dev_lin = max(dev_lin, abs(pred - es))
    row["E0"] = E0
    row["eq33_dev_measured_d"] = dev_meas
    row["eq33_dev_linear_d"] = dev_lin
    return row


def curve_figure(path, rows, key, ylabel, title, scale=1.0, logy=False, hlines=(), extra=()):
    grid = [i * 0.005 for i in range(0, 161)]
    series = []
    curves = []
    for i, r in enumerate(rows):
        pts = [(x, y * scale) for x, y in r["curves"][key] if y is not None and (not logy or y > 0)]
        curves.append(pts)
        series.append({"x": [p[0] for p in pts], "y": [p[1] for p in pts],
                       "label": r["name"] + (" (running)" if r["running"] else ""),
                       "color": s6.COLORS[(i + 2) % len(s6.COLORS)], "width": 0.9})
    if len(curves) >= 2:
        m, lo, hi = band(curves, grid)
        series.append({"x": grid, "y": lo, "label": "mean ± 1 sd", "color": "#000000", "dash": "4,3", "width": 1.2})
        series.append({"x": grid, "y": hi, "color": "#000000", "dash": "4,3", "width": 1.2})
        series.append({"x": grid, "y": m, "label": "mean", "color": "#000000", "width": 2.4})
    series += list(extra)
    s6.svg_figure(path, [dict(series=series, xlabel="axial strain eps_a = ln(h0 / h) (-)", ylabel=ylabel,
                              title=title, logy=logy, hlines=hlines)])


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    out, run_dirs = argv[1], argv[2:]
    os.makedirs(out, exist_ok=True)
    all_jobs = jobs(run_dirs)
    deps = [deposition_row(j) for j in all_jobs if j["name"].startswith("dep-")]
    deps_by_name = {d["name"]: d for d in deps}
    oeds = [oedometer_row(j, deps_by_name) for j in all_jobs if j["name"].startswith("oed-")]
    have = {r["name"] for r in oeds}
    oeds += [r for r in recorded_rows(run_dirs) if r["name"] not in have]
    # Runs that change the protocol (variant_of) are listed, apart, and kept out of
    # the ensemble's statistics and figures.
    variants = [r for r in oeds if r.get("variant")]
    oeds = [r for r in oeds if not r.get("variant")]
    fig5(os.path.join(out, "fig5_density_friction.svg"), [d for d in deps if not d["running"]])
    w = []
    w.append("# The paper's oedometer results over an ensemble (sample 6)\n")
    w.append("Made by `python3 bench/ensemble/report.py %s %s` from the runs of `bench/ensemble/run.py` "
             "(plans: `bench/ensemble/plan.py`). Means are over members; ± is the sample standard "
             "deviation (n - 1); n= is the number of members.\n" % (out, " ".join(run_dirs)))
    # ---- depositions
    w.append("## 1. Density against deposition friction (Fig. 5 made anew)\n")
    w.append("h0 is the height of the upper plate once it carries the seating stress "
             "(`deposition.seating_stress`, 1 kPa) with the sample at rest: what an oedometer reads "
             "when its cap is seated. n = N / (A h0), e and e* follow from the same h0, and so does the "
             "oedometer's strain origin. The highest skin point (the old definition) is shown beside it.\n")
    w.append("![Fig. 5](fig5_density_friction.svg)\n")
    w.append("| deposition friction | wall friction | members | n (1/m^3), seated h0 | against Table 1 | e | e* | h0 (cm) | n, highest point before seating | simulated s | wall time per run |")
    w.append("|---|---|---|---|---|---|---|---|---|---|---|")
    groups = {}
    for d in deps:
        if d["running"] or d["failed"]:
            continue
        groups.setdefault((d["mu"], d["wall_mu"]), []).append(d)
    for (mu, wmu), g in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1] or -1)):
        m, _, _ = mean_sd([d["n"] for d in g])
        walls = [d["wall"] for d in g if d["wall"]]
        w.append("| %s | %s | %d | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            s6.fmt(mu), s6.fmt(wmu), len(g), pm([d["n"] for d in g], 6),
            s6.fmt(s6.rel(m, PAPER_N6), pct=True, signed=True), pm([d["e"] for d in g]),
            pm([d["estar"] for d in g]), pm([d["h0"] for d in g], 4, 100), pm([d["n_top"] for d in g], 6),
            pm([d["time"] for d in g], 3), s6.fmt_s(sum(walls) / len(walls)) if walls else "–"))
    unsettled = [d["name"] for d in deps if d["at_rest"] is False]
    if unsettled:
        w.append("\nNot at rest at max_time (their n is the plate's last position): %s\n" % ", ".join(unsettled))
    running = [d["name"] for d in deps if d["running"]]
    if running:
        w.append("\nStill running (not counted): %s\n" % ", ".join(running))
    w.append("\nTable 1, sample 6: n = 158,800, e = 2.538, e* = 0.632, h0 = 13.5 cm. "
             "Section 3.1: n = 157,840 at mu ~ 0.08 for 333 shells.\n")
    # ---- oedometers
    if oeds:
        w.append("## 2. Oedometric compression at the paper's plate speed (0.05 m/s)\n")
        w.append("| member | sample n | e0 | reached eps_a | stress at 0.3 / 0.5 / 0.6 (MPa) | eps_a at e = 0.94 | stress at e = 0.94 (MPa) | rate on [0.15, 0.40] | d at 0.5 | steps | wall time |")
        w.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in oeds:
            dep = r["deposition"] or {}
            w.append("| %s%s | %s | %s | %s | %s / %s / %s | %s | %s | %s | %s | %s | %s |" % (
                r["name"], " (running)" if r["running"] else " (recorded)" if r.get("recorded")
                else " (ended by an error)" if r["failed"] else "", s6.fmt(dep.get("n"), 6), s6.fmt(r["e0"]),
                s6.fmt(r["eps_max"], 3), s6.fmt(_mpa(r["stress_0.3"])), s6.fmt(_mpa(r["stress_0.5"])),
                s6.fmt(_mpa(r["stress_0.6"])), s6.fmt(r["eps_e094"], 3), s6.fmt(_mpa(r["stress_e094"])),
                s6.fmt(r["rate"], 3), s6.fmt(r["d_50"], 3), s6.fmt(r["steps"]), s6.fmt_s(r["wall"])))
        w.append("\nStresses are means over eps_a ± %g (a 203-shell curve is a series of force-chain "
                 "collapses).\n" % WINDOW)
        if variants:
            w.append("Runs that change the paper's protocol, listed here and kept out of the ensemble "
                     "below (its statistics and figures):\n")
            w.append("| run | what it changes | reached eps_a | stress at 0.3 / 0.5 / 0.6 (MPa) | stress at e = 0.94 (MPa) | stress at e = 0.879 (MPa) | e where the stress reaches 5 MPa |")
            w.append("|---|---|---|---|---|---|---|")
            for r in variants:
                w.append("| %s%s | %s | %s | %s / %s / %s | %s | %s | %s |" % (
                    r["name"], " (running)" if r["running"] else " (ended by an error)" if r["failed"] else "",
                    r["variant"], s6.fmt(r["eps_max"], 3), s6.fmt(_mpa(r["stress_0.3"])),
                    s6.fmt(_mpa(r["stress_0.5"])), s6.fmt(_mpa(r["stress_0.6"])),
                    s6.fmt(_mpa(r["stress_e094"])), s6.fmt(_mpa(r["stress_e0879"])),
                    s6.fmt(r.get("e_at_5e+06"), 3)))
            w.append("")
        for r in oeds:
            if r.get("recorded"):
                w.append("%s (recorded): its run's data are gone; its numbers are read from %s. "
                         "It counts in the tables, and is not in the figures.\n" % (r["name"], r["source"]))
        w.append("### Against the paper\n")
        # A value at a fixed strain or density is final once a member has passed
        # it (plus the window), so running members count there; quantities over
        # the whole run (rate, medians, deviations) count finished members only.
        running_members = [r["name"] for r in oeds if r["running"]]
        oeds_all, oeds = oeds, [r for r in oeds if not r["running"]]
        if running_members:
            w.append("Values at a fixed strain or void ratio: every member past it (n in brackets), "
                     "running ones too (the value no longer changes). The rate on [0.15, 0.40] and d at 0.5 and 0.6 are final past them too. Quantities over the whole run: "
                     "finished members only (%d); still running: %s.\n" % (
                         len(oeds), ", ".join(running_members)))
        w.append("| quantity | ensemble (mean ± sd) | paper |")
        w.append("|---|---|---|")
        for x in STRAINS:
            w.append("| axial stress at eps_a = %g (MPa) | %s | %s |" % (
                x, pm([_mpa(r["stress_%g" % x]) for r in oeds_all], 3),
                "18.17 (Fig. 6b, 1926 shells)" if x == 0.6 else "curve not digitised"))
        w.append("| axial stress at e = 0.94 (MPa) | %s | 18.17 (sample 6's e at 60 %%: e0 = 2.538) |" % pm([_mpa(r["stress_e094"]) for r in oeds_all], 3))
        w.append("| eps_a where e = 0.94 | %s | 0.60 |" % pm([r["eps_e094"] for r in oeds_all], 3))
        w.append("| axial stress at e = 0.879 (MPa) | %s | 18.17 (sample 1's e at 60 %%: e0 = 2.423, the 18.17 MPa's own sample) |" % pm([_mpa(r["stress_e0879"]) for r in oeds_all], 3))
        w.append("| eps_a where e = 0.879 | %s | 0.60 (sample 1) |" % pm([r["eps_e0879"] for r in oeds_all], 3))
        for sig in STRESSES:
            paper = ("e 0.94 at eps_a 0.60 (sample 6's e at 60 %), 0.879 (sample 1's)"
                     if sig == PAPER_STRESS_60 else "curve not digitised")
            reached = [r for r in oeds_all if r.get("e_at_%g" % sig) is not None]
            text = ("e %s at eps_a %s" % (pm([r["e_at_%g" % sig] for r in reached], 3),
                                          pm([r["eps_at_%g" % sig] for r in reached], 3))
                    if reached else "")
            short = [r for r in oeds_all if r.get("e_at_%g" % sig) is None and not r.get("recorded")]
            if short:
                text += ("; " if text else "") + "not reached by %d (%s)" % (len(short), ", ".join(
                    "%s%s, to %s MPa" % (r["name"], " running" if r["running"] else "",
                                          s6.fmt(_mpa(max((y for _, y in r["curves"]["stress"]),
                                                          default=None)), 3))  # peak, unaveraged
                    for r in short))
            if any(r.get("recorded") for r in oeds_all):
                text += ("; " if text else "") + "recorded members have no curve"
            w.append("| void ratio where the stress first reaches %g MPa | %s | %s |" % (
                sig * 1e-6, text, paper))
        w.append("| breakage rate on [0.15, 0.40] | %s | 2 |" % pm([r["rate"] for r in oeds_all], 3))
        w.append("| broken-cluster fraction d at eps_a = 0.5 | %s | 1 (\"once all the initial bonds are broken, eps_a >= 50 %%\") |" % pm([r["d_50"] for r in oeds_all], 3))
        w.append("| d at eps_a = 0.6 | %s | 1 (\"all grains are crushed\", Fig. 6b) |" % pm([r["d_60"] for r in oeds_all], 3))
        w.append("| inertial number, median over the run | %s | of the order of 1e-4 |" % pm([r["I_median"] for r in oeds], 3))
        w.append("| inertial number, median past eps_a = 0.2 | %s | |" % pm([r["I_median_late"] for r in oeds], 3))
        w.append("| fraction of rows with I > 1e-3 | %s | |" % pm([r["I_frac_above_1e3"] for r in oeds], 3))
        w.append("| max \\|e* - Eq. 3.3\\| with the measured d | %s | |" % pm([r["eq33_dev_measured_d"] for r in oeds], 3))
        w.append("| max \\|e* - Eq. 3.3\\| with d = 2 eps_a | %s | |" % pm([r["eq33_dev_linear_d"] for r in oeds], 3))
        w.append("")
        # The figures draw every member with curves, running ones too.
        oeds = [r for r in oeds_all if r["curves"] is not None]
        if oeds:
            MPa = 1e-6
            curve_figure(os.path.join(out, "fig7_stress_strain.svg"), oeds, "stress", "axial stress (MPa)",
                         "Fig. 7: axial stress, sample 6 ensemble (0.05 m/s)", scale=MPa, logy=True,
                         hlines=[(18.17, "paper, eps_a = 60 %: 18.17 MPa", "#1b7837", "6,3")])
            line = [(x, min(1.0, 2 * (x - 0.15) + _mean_at(oeds, "d", 0.15))) for x in (0.15, 0.2, 0.3, 0.4)]
            curve_figure(os.path.join(out, "fig8_breakage.svg"), oeds, "d", "broken-cluster fraction d (-)",
                         "Fig. 8: broken clusters, with the paper's rate 2 on [0.15, 0.40]",
                         extra=[{"x": [p[0] for p in line], "y": [p[1] for p in line],
                                 "label": "rate 2 (paper)", "color": "#1b7837", "dash": "6,3", "width": 2}])
            ex = []
            for i, r in enumerate(oeds[:1]):
                e0, E0 = r["e0"], r["E0"]
                xs = [k * 0.01 for k in range(0, 81)]
                e = [(1 + e0) * math.exp(-x) - 1 for x in xs]
                lin = [(ee - (1 - min(1, 2 * x)) * E0) / (1 + (1 - min(1, 2 * x)) * E0) for ee, x in zip(e, xs)]
                ex.append({"x": xs, "y": lin, "label": "Eq. 3.3, d = 2 eps_a (e0 of %s)" % r["name"],
                           "color": "#1b7837", "dash": "6,3", "width": 2})
            curve_figure(os.path.join(out, "fig9_void_ratios.svg"), oeds, "estar",
                         "void ratio e* (-)", "Fig. 9/11: e* of each member beside Eq. 3.3", extra=ex)
            curve_figure(os.path.join(out, "fig_inertial_number.svg"), oeds, "I", "inertial number I (-)",
                         "Inertial number", logy=True,
                         hlines=[(1e-4, "paper: of the order of 1e-4", "#1b7837", "6,3"),
                                 (1e-3, "quasi-static limit 1e-3", "#b2182b", "2,3")])
            w.append("![Fig. 7](fig7_stress_strain.svg)\n")
            w.append("![Fig. 8](fig8_breakage.svg)\n")
            w.append("![Fig. 9](fig9_void_ratios.svg)\n")
            w.append("![I](fig_inertial_number.svg)\n")
    loads = inspect_rows(run_dirs)
    if loads:
        load_section(w, loads)
    with open(os.path.join(out, "report.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(w) + "\n")
    print("wrote %s" % os.path.join(out, "report.md"))


def inspect_rows(run_dirs):
    """The contact_load records of RUN_DIR/inspect/NAME-STEP.json, by member and step."""
    rows = []
    for d in run_dirs:
        folder = os.path.join(d, "inspect")
        if not os.path.isdir(folder):
            continue
        for f in sorted(os.listdir(folder)):
            m = re.match(r"(.+)-([0-9]+)\.json$", f)
            rec = s6.read_json(os.path.join(folder, f)) if m else None
            if rec and rec.get("type") == "contact_load":
                rec["member"] = m.group(1)
                rows.append(rec)
    rows.sort(key=lambda r: (r["member"], r["step"]))
    return rows


def load_section(w, rows):
    w.append("## 3. What carries the load (`dem inspect` on checkpoints)\n")
    w.append("Each row is one checkpoint of a member (bench/ensemble/inspect.sh). Forces are the elastic "
             "normal forces k_n delta of the active contacts; overlaps are over the smaller rounding "
             "radius of the two bodies (the paper's sectors: r = 0.5 mm). \"1-contact pairs\": the share of the "
             "body-body normal force carried by pairs touching through a single sub-element contact; "
             "\"inside shells\": by pairs of sectors of one shell (fragments of a broken cluster). "
             "Bonds: the compression carried by intact bonds (mode I, Eq. 2.1) beside the contacts' "
             "total.\n")
    w.append("| member | eps_a | e | stress (MPa) | d | intact bonds | active contacts | contacts per touching pair | 1-contact pairs | inside shells | overlap/r p50 / p99 / max | top / mould / bottom force (kN) | bond compression / contact force (kN) |")
    w.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        st, bp, k = r["state"], r["body_pairs"], r["by_kind"]
        rel = [k[x]["overlap_over_r"] for x in k if k[x]["overlap_over_r"]]
        p50 = max(x["p50"] for x in rel) if rel else None
        p99 = max(x["p99"] for x in rel) if rel else None
        mx = max(x["max"] for x in rel) if rel else None
        walls = r["walls"]
        wall_kn = " / ".join(s6.fmt(walls[n]["normal_force_N"] * 1e-3, 3) if n in walls else "–"
                             for n in ("top", "mould", "bottom"))
        one = bp["by_contact_count"][0]["normal_force_share"] if bp["by_contact_count"] else None
        bonds = r["bonds"]
        w.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s / %s / %s | %s | %s / %s |" % (
            r["member"], s6.fmt(st.get("axial_strain"), 3), s6.fmt(st.get("void_ratio"), 3),
            s6.fmt(_mpa(st.get("axial_stress")), 3), s6.fmt(st.get("clusters_broken_fraction"), 3),
            s6.fmt(bonds["intact"]), s6.fmt(r["active_contacts"]), s6.fmt(bp["mean_contacts_per_pair"], 3),
            s6.fmt(one, 3), s6.fmt(bp["inside_one_shell"]["normal_force_share"], 3),
            s6.fmt(p50, 3), s6.fmt(p99, 3), s6.fmt(mx, 3), wall_kn,
            s6.fmt(bonds["compression_N"] * 1e-3, 4), s6.fmt(r["normal_force_N"] * 1e-3, 4)))
    w.append("")


def _mpa(v):
    return None if v is None else v * 1e-6


def _mean_at(rows, key, x):
    vals = [s6.interp_at(r["curves"][key], x) for r in rows]
    m, _, _ = mean_sd(vals)
    return m or 0.0


if __name__ == "__main__":
    main(sys.argv)

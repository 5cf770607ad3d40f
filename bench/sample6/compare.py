#!/usr/bin/env python3
"""Compare oedometer runs of one deposited sample: does a change of the time step
(or anything else that should not matter) change the results?

Usage: python3 bench/sample6/compare.py REF_DIR RUN_DIR [RUN_DIR ...]
           [--label NAME ...] [--md FILE] [--svg FILE]

Each DIR is a bench/sample6/run.sh output directory (its oedometer.ndjson is read;
an unfinished run is compared over the strain it has reached). The first is the
reference. For every other run, over the strain range both runs cover:

  - the axial stress at eps_a = 0.01, 0.02, ...: the largest relative difference,
    where the reference's stress is above 10 % of its largest value (the first
    few percent of strain carry almost no load, and a relative difference of
    nearly nothing says nothing);
  - the mean stress over strain windows of 0.05 (the integral of the stress over
    the window, divided by its width): the largest relative difference;
  - the work per unit volume W(eps) = integral of stress d eps_a from 0, at the
    window ends: the largest relative difference;
  - the broken-cluster fraction at eps_a = 0.01, 0.02, ...: the largest absolute
    difference;
  - the breakage rate (slope of d against eps_a) fitted on [0.15, 0.40], or on
    [0.15, the strain reached] for an unfinished run;

against the issue's criteria (stress within 2 %, breakage within 0.02); with two
runs or more, a last table sets their largest differences side by side. Prints a
Markdown report (--md also writes it to FILE); --svg draws the runs and their
differences. A sample of a few hundred shells is chaotic: two runs that differ in
anything drift apart contact by contact, so a pair of runs that differ by a
perturbation that is not the time step (a control) tells how much of a
difference is the step's.
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report  # noqa: E402  (the readers and the SVG plots of the sample-6 report)

STRESS_TOL = 0.020      # the issue: stress-strain within 2 %
BREAKAGE_TOL = 0.02     # the issue: breakage within 0.02
WINDOW = 0.05
GRID = 0.01
LOAD_FLOOR = 0.10       # pointwise stress compared where ref > 10 % of its maximum
COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"]


def load(directory):
    path = os.path.join(directory, "oedometer.ndjson")
    run = report.read_ndjson(path)
    if not run["exists"]:
        sys.exit("compare.py: no %s" % path)
    rows = run["history"]
    eps = report.col(rows, "axial_strain")
    if not eps:
        sys.exit("compare.py: %s has no axial_strain history" % path)
    run["stress"] = report.pairs(eps, report.col(rows, "axial_stress"))
    run["d"] = report.pairs(eps, report.col(rows, "clusters_broken_fraction"))
    run["bonds"] = report.pairs(eps, report.col(rows, "bonds_broken_fraction"))
    run["eps_max"] = max(e for e in eps if e is not None)
    run["steps"] = max((r.get("step", 0) for r in rows), default=0)
    run["time"] = max((r.get("time", 0) for r in rows), default=0)
    spec = report.read_json(os.path.join(directory, "oedometer.json")) or {}
    run["dt_fraction"] = (spec.get("time") or {}).get("dt_fraction", 0.4)
    return run


def upto(points, emax):
    return [(x, y) for x, y in points if x <= emax]


def integral(points, a, b):
    """Trapezoid integral of y dx over [a, b] (points sorted by x, monotone x)."""
    total = 0.0
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        lo, hi = max(x0, a), min(x1, b)
        if hi <= lo or x1 == x0:
            continue
        ylo = y0 + (y1 - y0) * (lo - x0) / (x1 - x0)
        yhi = y0 + (y1 - y0) * (hi - x0) / (x1 - x0)
        total += 0.5 * (ylo + yhi) * (hi - lo)
    return total


def monotone(points):
    """The points with strictly increasing x (the plate only advances, but a
    repeated row or a rounding tie would break the interpolation)."""
    out = []
    for x, y in points:
        if not out or x > out[-1][0]:
            out.append((x, y))
    return out


def grid(emax, step):
    k, out = 1, []
    while k * step <= emax + 1e-12:
        out.append(round(k * step, 10))
        k += 1
    return out


def rate(points, emax):
    hi = min(0.40, emax)
    if hi < 0.20:
        return None
    fit = report.linfit([(x, y) for x, y in points if 0.15 <= x <= hi])
    return None if fit is None else (fit[0], hi, fit[2])


def compare(ref, run):
    emax = min(ref["eps_max"], run["eps_max"])
    rs, vs = monotone(ref["stress"]), monotone(run["stress"])
    rd, vd = monotone(ref["d"]), monotone(run["d"])
    smax = max((y for x, y in rs if x <= emax), default=0.0)
    out = {"emax": emax, "points": [], "windows": []}
    worst_s = worst_d = 0.0
    at_s = at_d = None
    for e in grid(emax, GRID):
        a, b = report.interp_at(rs, e), report.interp_at(vs, e)
        da, db = report.interp_at(rd, e), report.interp_at(vd, e)
        if None in (a, b, da, db):
            continue
        ds = (b - a) / a if a > LOAD_FLOOR * smax and a != 0 else None
        out["points"].append((e, a, b, ds, da, db))
        if ds is not None and abs(ds) > worst_s:
            worst_s, at_s = abs(ds), e
        if abs(db - da) > worst_d:
            worst_d, at_d = abs(db - da), e
    worst_w = worst_work = 0.0
    at_w = at_work = None
    lo = 0.0
    while lo + WINDOW <= emax + 1e-12:
        hi = lo + WINDOW
        ma, mb = integral(rs, lo, hi) / WINDOW, integral(vs, lo, hi) / WINDOW
        wa, wb = integral(rs, 0, hi), integral(vs, 0, hi)
        dm = (mb - ma) / ma if ma > 0 else None
        dw = (wb - wa) / wa if wa > 0 else None
        out["windows"].append((lo, hi, ma, mb, dm, wa, wb, dw))
        if dm is not None and ma > LOAD_FLOOR * smax and abs(dm) > worst_w:
            worst_w, at_w = abs(dm), (lo, hi)
        if dw is not None and wa > 0 and abs(dw) > worst_work and hi >= 0.1:
            worst_work, at_work = abs(dw), hi
        lo = round(hi, 10)
    out.update(worst_s=worst_s, at_s=at_s, worst_d=worst_d, at_d=at_d, worst_w=worst_w,
               at_w=at_w, worst_work=worst_work, at_work=at_work,
               rate_ref=rate(rd, emax), rate_run=rate(vd, emax))
    return out


def verdict(value, tol, where, kind="stress"):
    if where is None:
        return "nothing to compare yet"
    limit = "%g %%" % (100 * tol) if kind == "stress" else "%g" % tol
    return ("within " if value <= tol else "outside ") + limit


def cell(value, where, pct=True):
    if where is None:
        return "-"
    return "%.2f %%" % (100 * value) if pct else "%.4f" % value


def main(argv):
    args, labels, md_path, svg_path = [], [], None, None
    it = iter(argv[1:])
    for a in it:
        if a == "--label":
            labels.append(next(it, None) or sys.exit("compare.py: --label needs a name"))
        elif a == "--md":
            md_path = next(it, None) or sys.exit("compare.py: --md needs a file")
        elif a == "--svg":
            svg_path = next(it, None) or sys.exit("compare.py: --svg needs a file")
        elif a in ("-h", "--help"):
            print(__doc__)
            return 0
        elif a.startswith("-"):
            sys.exit("compare.py: unknown option %s" % a)
        else:
            args.append(a)
    if len(args) < 2:
        sys.exit("usage: compare.py REF_DIR RUN_DIR [RUN_DIR ...] [--label NAME ...] [--md FILE] [--svg FILE]")
    runs = [load(d) for d in args]
    names = labels + [None] * (len(runs) - len(labels))
    for i, r in enumerate(runs):
        names[i] = names[i] or "%s (dt_fraction %g)" % (os.path.basename(os.path.normpath(args[i])),
                                                        r["dt_fraction"])
    ref = runs[0]
    lines = ["# Oedometer runs compared with `%s`" % names[0], ""]
    lines.append("| run | dt_fraction | steps | simulated s | eps_a reached | finished |")
    lines.append("|---|---|---|---|---|---|")
    for n, r in zip(names, runs):
        lines.append("| %s | %g | %s | %.4f | %.4f | %s |" % (
            n, r["dt_fraction"], format(r["steps"], ","), r["time"], r["eps_max"],
            "yes" if r["summary"] else "no"))
    results = []
    for n, r in zip(names[1:], runs[1:]):
        c = compare(ref, r)
        results.append((n, r, c))
        lines += ["", "## %s against %s, over eps_a in [0, %.3f]" % (n, names[0], c["emax"]), ""]
        lines.append("| measure | largest difference | where | criterion |")
        lines.append("|---|---|---|---|")
        lines.append("| stress at eps_a = 0.01, 0.02, ... (where ref > %d %% of its max) | %s | eps_a = %s | %s |"
                     % (100 * LOAD_FLOOR, cell(c["worst_s"], c["at_s"]), c["at_s"],
                        verdict(c["worst_s"], STRESS_TOL, c["at_s"])))
        lines.append("| mean stress over windows of %.2f (where ref > %d %% of its max) | %s | %s | %s |"
                     % (WINDOW, 100 * LOAD_FLOOR, cell(c["worst_w"], c["at_w"]),
                        "[%.2f, %.2f]" % c["at_w"] if c["at_w"] else "-",
                        verdict(c["worst_w"], STRESS_TOL, c["at_w"])))
        lines.append("| work W = integral of stress d eps_a from 0 (eps_a >= 0.1) | %s | eps_a = %s | %s |"
                     % (cell(c["worst_work"], c["at_work"]), c["at_work"],
                        verdict(c["worst_work"], STRESS_TOL, c["at_work"])))
        lines.append("| broken-cluster fraction at eps_a = 0.01, 0.02, ... | %s | eps_a = %s | %s |"
                     % (cell(c["worst_d"], c["at_d"] or (c["points"] and "all"), pct=False), c["at_d"],
                        verdict(c["worst_d"], BREAKAGE_TOL, c["at_d"] or (c["points"] and "all"), "breakage")))
        if c["rate_ref"] and c["rate_run"]:
            lines.append("| breakage rate on [0.15, %.2f] | %.3f vs %.3f (R^2 %.3f, %.3f) | | |"
                         % (c["rate_ref"][1], c["rate_ref"][0], c["rate_run"][0], c["rate_ref"][2],
                            c["rate_run"][2]))
        lines += ["", "| eps_a window | mean stress ref (MPa) | run (MPa) | diff | W ref (kJ/m^3) | W run | diff |",
                  "|---|---|---|---|---|---|---|"]
        for lo, hi, ma, mb, dm, wa, wb, dw in c["windows"]:
            lines.append("| [%.2f, %.2f] | %.4f | %.4f | %s | %.3f | %.3f | %s |" % (
                lo, hi, ma / 1e6, mb / 1e6, "-" if dm is None else "%+.2f %%" % (100 * dm),
                wa / 1e3, wb / 1e3, "-" if dw is None else "%+.2f %%" % (100 * dw)))
        lines += ["", "| eps_a | stress ref (MPa) | run (MPa) | diff | d ref | d run | diff |",
                  "|---|---|---|---|---|---|---|"]
        for e, a, b, ds, da, db in c["points"][4::5]:
            lines.append("| %.2f | %.4f | %.4f | %s | %.3f | %.3f | %+.3f |" % (
                e, a / 1e6, b / 1e6, "-" if ds is None else "%+.2f %%" % (100 * ds), da, db, db - da))
    if len(results) > 1:
        # Side by side: a time-step run's differences beside a control's (a run
        # that differs from the reference by something that should not matter)
        # say whether the step's effect stands out of the chaos.
        lines += ["", "## Side by side, each against %s" % names[0], "",
                  "Each column over its own common strain range (%s)."
                  % ", ".join("%.3f" % c["emax"] for _, _, c in results), "",
                  "| measure | " + " | ".join(n for n, _, _ in results) + " |",
                  "|---|" + "---|" * len(results)]
        rows = [("stress at eps_a = 0.01, 0.02, ...", "worst_s", "at_s", True),
                ("mean stress over windows of %.2f" % WINDOW, "worst_w", "at_w", True),
                ("work W (eps_a >= 0.1)", "worst_work", "at_work", True),
                ("broken-cluster fraction d", "worst_d", "at_d", False)]
        for label, key, at, pct in rows:
            lines.append("| %s | " % label + " | ".join(
                cell(c[key], c[at] if at != "at_d" else (c[at] or (c["points"] and "all")), pct)
                for _, _, c in results) + " |")
        if all(c["rate_ref"] and c["rate_run"] for _, _, c in results):
            lines.append("| breakage rate (reference %.3f) | " % results[0][2]["rate_ref"][0] + " | ".join(
                "%.3f on [0.15, %.2f]" % (c["rate_run"][0], c["rate_run"][1]) for _, _, c in results) + " |")
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    if md_path:
        with open(md_path, "w", encoding="utf-8") as f:
            f.write(text)
    if svg_path:
        emax = min(r["eps_max"] for r in runs)
        stress, brk, diff = [], [], []
        for i, (n, r) in enumerate(zip(names, runs)):
            color = COLORS[i % len(COLORS)]
            s = upto(r["stress"], emax)
            d = upto(r["d"], emax)
            stress.append({"x": [x for x, _ in s], "y": [y / 1e6 for _, y in s], "label": n,
                           "color": color, "dash": None if i == 0 else "6,3", "width": 1.2})
            brk.append({"x": [x for x, _ in d], "y": [y for _, y in d], "label": n, "color": color,
                        "dash": None if i == 0 else "6,3", "width": 1.2})
        for i, (n, r, c) in enumerate(results):
            color = COLORS[(i + 1) % len(COLORS)]
            diff.append({"x": [p[0] for p in c["points"]],
                         "y": [None if p[3] is None else 100 * p[3] for p in c["points"]],
                         "label": "stress, %s (%%)" % n, "color": color, "dash": None, "width": 1.2})
            diff.append({"x": [0.5 * (w[0] + w[1]) for w in c["windows"]],
                         "y": [None if w[4] is None else 100 * w[4] for w in c["windows"]],
                         "label": "window mean stress (%%)", "color": color, "dash": "2,2", "width": 2})
        report.svg_figure(svg_path, [
            {"series": stress, "xlabel": "axial strain eps_a (-)", "ylabel": "axial stress (MPa)",
             "title": "stress-strain"},
            {"series": brk, "xlabel": "axial strain eps_a (-)", "ylabel": "broken-cluster fraction d (-)",
             "title": "breakage"},
            {"series": diff, "xlabel": "axial strain eps_a (-)", "ylabel": "relative difference (%)",
             "title": "run - reference, relative to the reference",
             "hlines": ((2, "+2 %", "#888", "4,4"), (-2, "-2 %", "#888", "4,4"))},
        ], title="oedometer runs compared")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

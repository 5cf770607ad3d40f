#!/usr/bin/env python3
"""Compares the oedometers of a screening (plan.py screen): one row per variant.

Usage: bench/ensemble/screen.py [--base MPA] RUN_DIR [OUT.md]

RUN_DIR holds run.py's outputs (NAME.ndjson, NAME.spec.json). For each job:
the axial stress at eps_a = 0.3, 0.5, 0.6 and at the void ratios e = 0.94
(sample 6's e at the paper's 60 %) and e = 0.879 (sample 1's, whose stress the
paper quotes: 18.17 MPa), each a mean over eps_a +- 0.01 as in report.py; the
ratio of the stress at e = 0.94 to the first job's (the baseline), or to
--base MPA when the baseline ran elsewhere (screening.md's recorded one); the intact
bonds at the end; the median inertial number past eps_a = 0.2. A job still
running shows what it has reached. Writes markdown to OUT.md, or stdout.
Python 3 standard library only.
"""
import json
import os
import sys

WINDOW = 0.01
TARGETS_E = (0.94, 0.879)
STRAINS = (0.3, 0.5, 0.6)


def rows_of(path):
    """History rows, the last one of each step (a resumed run repeats steps)."""
    by_step, summary = {}, None
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith('{"type":"history"'):
                r = json.loads(line)
                by_step[r["step"]] = r
            elif line.startswith('{"type":"summary"'):
                summary = json.loads(line)
    return [by_step[k] for k in sorted(by_step)], summary


def stress_at(rows, x):
    """Mean axial stress (MPa) over eps_a in [x - WINDOW, x + WINDOW], once passed."""
    if x is None or not rows or rows[-1]["axial_strain"] < x + WINDOW:
        return None
    v = [r["axial_stress"] for r in rows if abs(r["axial_strain"] - x) <= WINDOW]
    return sum(v) / len(v) / 1e6 if v else None


def strain_at_e(rows, e):
    return next((r["axial_strain"] for r in rows if r["void_ratio"] <= e), None)


def fmt(x, digits=3):
    return "–" if x is None else "%.*g" % (digits, x)


def main(argv):
    argv = list(argv)
    base = None
    if len(argv) > 2 and argv[1] == "--base":
        try:
            base = float(argv[2])
        except ValueError:
            sys.exit("screen.py: --base wants the baseline's stress at e = 0.94 in MPa, not %r" % argv[2])
        del argv[1:3]
    if len(argv) < 2:
        sys.exit(__doc__)
    run_dir = argv[1]
    names = []
    jobs_file = os.path.join(run_dir, "jobs.json")
    if os.path.exists(jobs_file):
        names = [j["name"] for j in json.load(open(jobs_file, encoding="utf-8"))]
    else:
        names = sorted(f[:-7] for f in os.listdir(run_dir) if f.endswith(".ndjson"))
    out = ["| variant | spec name | reached eps_a | stress at eps_a 0.3 / 0.5 / 0.6 (MPa) "
           "| eps_a at e = 0.94 | stress at e = 0.94 (MPa) | / base | eps_a at e = 0.879 "
           "| stress at e = 0.879 (MPa) | intact bonds at the end | I, median past 0.2 | wall time |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in names:
        path = os.path.join(run_dir, name + ".ndjson")
        if not os.path.exists(path):
            continue
        rows, summary = rows_of(path)
        if not rows:
            continue
        spec = json.load(open(os.path.join(run_dir, name + ".spec.json"), encoding="utf-8"))
        at = {}
        for e in TARGETS_E:
            x = strain_at_e(rows, e)
            at[e] = (x, stress_at(rows, x))
        s94 = at[0.94][1]
        if base is None:
            base = s94
        ratio = s94 / base if s94 is not None and base else None
        late = sorted(r["inertial_number"] for r in rows
                      if r["axial_strain"] >= 0.2 and r.get("inertial_number"))
        last = rows[-1]
        intact = 1 - last["bonds_broken_fraction"]
        wall = summary.get("wall_time_s") if summary else None
        out.append("| %s%s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            name, "" if summary else " (running)", spec.get("name", ""),
            fmt(last["axial_strain"]), " / ".join(fmt(stress_at(rows, x)) for x in STRAINS),
            fmt(at[0.94][0]), fmt(s94), fmt(ratio, 2), fmt(at[0.879][0]), fmt(at[0.879][1]),
            "%.1f %%" % (100 * intact), fmt(late[len(late) // 2] if late else None, 2),
            "%.0f min" % (wall / 60) if wall else "–"))
    text = "\n".join(out) + "\n"
    if len(argv) > 2:
        with open(argv[2], "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main(sys.argv)

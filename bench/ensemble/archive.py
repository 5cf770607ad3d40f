#!/usr/bin/env python3
"""Keeps a thinned copy of finished ensemble members, small enough to commit.

Usage: python3 bench/ensemble/archive.py [--strain-step 0.002] [--time-step 0.01]
                                          RUN_DIR DEST_DIR NAME [NAME ...]

A run directory of bench/ensemble/run.py lives on the machine that ran it, and
a machine can be wiped between sessions; the report (bench/ensemble/report.py)
pools members only from directories it can read. This copies each finished
member NAME of RUN_DIR into DEST_DIR in the same layout (NAME.spec.json,
NAME.log, NAME.ndjson), so that DEST_DIR is itself a run directory the report
reads beside live ones:

- NAME.spec.json and NAME.log are copied whole (the log's first line names the
  engine);
- NAME.ndjson keeps the summary and the checkpoint records whole, drops the
  progress lines and (unless `--keep-events`) the bond-break events, which the
  report does not read and which are most of a thinned file, and of the history: for an oedometer one row per `--strain-step` of axial
  strain, for a deposition one row per `--time-step` simulated seconds plus the
  last row before the seating plate arrives (the fall's top), always the first
  and the last row, the columns the report reads, floats to 7 significant digits.

The report's stresses are means over eps_a +- 0.01, so a 0.002 strain step
keeps about ten rows per window; `--check` reports, for every number of the
report's member rows, the largest relative difference between the member read
from RUN_DIR and from its thinned copy. A member still running (no summary) is
refused: its copy would be out of date at once. A failed member (an error
record and run.py's NAME.failed marker) is kept with both: what it reached
before the error still counts in the report. Python 3 standard library only.
"""

import argparse
import json
import os
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))

# The history columns bench/ensemble/report.py reads, and a few that say where a row is.
OEDOMETER_COLUMNS = ("step", "time", "axial_strain", "axial_stress", "bottom_stress",
                     "sample_height", "contacts", "clusters_broken_fraction",
                     "bonds_broken_fraction", "fragments", "void_ratio", "void_ratio_star",
                     "inertial_number")
DEPOSITION_COLUMNS = ("step", "time", "contacts", "packing_height", "plate_height",
                      "plate_stress", "number_density", "void_ratio", "void_ratio_star",
                      "kinetic_energy")


def rounded(v):
    if isinstance(v, float):
        return float("%.7g" % v)
    return v


def thin(history, kind, strain_step, time_step):
    """The rows kept, in order (see the module's text)."""
    if not history:
        return []
    keep = [0]
    if kind == "oedometer":
        last = history[0].get("axial_strain") or 0.0
        for i, r in enumerate(history[1:], 1):
            x = r.get("axial_strain")
            if x is not None and x >= last + strain_step * (1 - 1e-9):
                keep.append(i)
                last = x
    else:
        last = history[0].get("time", 0.0)
        fall_end = None
        for i, r in enumerate(history):
            if r.get("plate_height") is None:
                fall_end = i
            else:
                break
        for i, r in enumerate(history[1:], 1):
            if r.get("time", 0.0) >= last + time_step or i == fall_end or i == (fall_end or 0) + 1:
                keep.append(i)
                last = r.get("time", 0.0)
    if keep[-1] != len(history) - 1:
        keep.append(len(history) - 1)
    return sorted(set(keep))


def archive(run_dir, dest, name, strain_step, time_step, keep_events=False):
    src = os.path.join(run_dir, name + ".ndjson")
    records = []
    if not os.path.exists(src):
        raise SystemExit(f"archive.py: {src}: no such member in {run_dir}")
    with open(src, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if line:
                records.append(json.loads(line))
    summary = next((r for r in records if r.get("type") == "summary"), None)
    failed = os.path.exists(os.path.join(run_dir, name + ".failed"))
    error = next((r for r in records if r.get("type") == "error"), None)
    if summary is None and not (failed and error):
        raise SystemExit(f"archive.py: {src}: no summary record (the member is still running); "
                         "only members that ended are archived")
    if summary is not None:
        kind = summary.get("kind")
    else:  # a failed member: what it reached is kept, with its error and its marker
        kind = "oedometer" if any("axial_strain" in r for r in records
                                  if r.get("type") == "history") else "deposition"
    if kind not in ("oedometer", "deposition"):
        raise SystemExit(f"archive.py: {src}: kind {kind!r}: only oedometer and deposition "
                         "members are archived")
    columns = OEDOMETER_COLUMNS if kind == "oedometer" else DEPOSITION_COLUMNS
    history = [r for r in records if r.get("type") == "history"]
    rows = [history[i] for i in thin(history, kind, strain_step, time_step)]
    os.makedirs(dest, exist_ok=True)
    out = os.path.join(dest, name + ".ndjson")
    with open(out + ".tmp", "w", encoding="utf-8") as f:
        for r in records:
            t = r.get("type")
            if t in ("history", "progress") or (t == "event" and not keep_events):
                continue
            f.write(json.dumps(r, separators=(",", ":")) + "\n")
        for r in rows:
            kept = {"type": "history"}
            kept.update({c: rounded(r[c]) for c in columns if c in r})
            f.write(json.dumps(kept, separators=(",", ":")) + "\n")
    os.replace(out + ".tmp", out)
    for ext in (".spec.json", ".log", ".failed"):
        p = os.path.join(run_dir, name + ext)
        if os.path.exists(p):
            shutil.copyfile(p, os.path.join(dest, name + ext) + ".tmp")
            os.replace(os.path.join(dest, name + ext) + ".tmp", os.path.join(dest, name + ext))
    return out, len(history), len(rows)


def check(run_dir, dest, names):
    """Largest relative difference of the report's member numbers, full against thinned."""
    import importlib.util  # noqa: PLC0415

    # bench/ensemble/report.py under its own name: it imports bench/sample6/report.py as "report".
    spec = importlib.util.spec_from_file_location("ensemble_report", os.path.join(HERE, "report.py"))
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)

    worst = {}
    for name in names:
        full = report.read_job(run_dir, name)
        thinned = report.read_job(dest, name)
        if any("axial_strain" in r for r in full["history"][:1]):
            a = report.oedometer_row(full, {})
            b = report.oedometer_row(thinned, {})
        else:
            a = report.deposition_row(full)
            b = report.deposition_row(thinned)
        for k, va in a.items():
            vb = b.get(k)
            if isinstance(va, float) and isinstance(vb, float) and va != 0:
                d = abs(vb - va) / abs(va)
                if d > worst.get(k, (0, ""))[0]:
                    worst[k] = (d, name)
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("dest_dir")
    ap.add_argument("names", nargs="+")
    ap.add_argument("--strain-step", type=float, default=0.002)
    ap.add_argument("--time-step", type=float, default=0.01)
    ap.add_argument("--keep-events", action="store_true", help="keep the bond-break events")
    ap.add_argument("--check", action="store_true",
                    help="compare the report's numbers from the full and the thinned member")
    a = ap.parse_args(argv)
    if not (a.strain_step > 0 and a.time_step > 0):
        ap.error("--strain-step and --time-step must be > 0")
    if os.path.realpath(a.run_dir) == os.path.realpath(a.dest_dir):
        ap.error("DEST_DIR must not be RUN_DIR (the thinned copy would replace the run)")
    for name in a.names:
        out, n_in, n_out = archive(a.run_dir, a.dest_dir, name, a.strain_step, a.time_step,
                                     a.keep_events)
        print(f"{out}: {n_out} of {n_in} history rows, {os.path.getsize(out):,} bytes")
    if a.check:
        for k, (d, name) in sorted(check(a.run_dir, a.dest_dir, a.names).items()):
            print(f"  {k}: {d:.2e} ({name})")


if __name__ == "__main__":
    main()

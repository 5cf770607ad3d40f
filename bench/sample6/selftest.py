#!/usr/bin/env python3
"""Self-test of report.py on synthetic NDJSON (no engine needed).

Usage: python3 bench/sample6/selftest.py [KEEP_DIR]

Writes made-up deposition and oedometer outputs (a fake deposition of 50 history
rows; a fake oedometer of 200 rows where d rises at a slope of 2 on [0.15, 0.40]
and e = (1 + e0) exp(-eps) - 1 exactly, e* = Eq. 3.3 with that d) into a temporary
directory (or KEEP_DIR), runs report.py on it, and checks that the report says
what the data were made to say and that every SVG parses as XML with its
coordinates inside the picture. Two more cases: an oedometer that stopped at
eps = 0.3, and a deposition alone. The synthetic files are test input only; they
are not results and are not kept unless KEEP_DIR is given.
"""

import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
V_ENV = math.pi * 8.5e-3 ** 2 * 17e-3
V_S = 12 * 1.48321e-7
E0C = V_ENV / V_S - 1
N, D = 203, 0.11
AREA = math.pi * D * D / 4


def write(path, records):
    with open(path, "w") as f:
        for r in records:
            f.write(r if isinstance(r, str) else json.dumps(r))
            f.write("\n")


def deposition(out):
    rows = []
    for i in range(50):
        t = 0.01 * i
        h = 0.1353 + (0.30 - 0.1353) * math.exp(-t / 0.06)
        n = N / (AREA * h)
        rows.append({"type": "history", "step": 48000 * i, "time": t,
                     "kinetic_energy": 0.4 * math.exp(-t / 0.03) + 1e-9, "contacts": 10 * i,
                     "bonds_broken_fraction": 0.0, "clusters_broken_fraction": 0.0, "fragments": N,
                     "packing_height": h, "number_density": n,
                     "void_ratio": 1 / (n * V_S) - 1, "void_ratio_star": 1 / (n * V_ENV) - 1})
        if i % 10 == 5:
            rows.append({"type": "progress", "fraction": i / 50, "step": 48000 * i,
                         "steps_per_second": 900.0, "eta_seconds": 100.0})
    last = rows[-1]
    summary = {"type": "summary", "kind": "deposition", "shells": N, "mould_diameter": D,
               "number_density": last["number_density"], "void_ratio": last["void_ratio"],
               "void_ratio_star": last["void_ratio_star"], "packing_height": last["packing_height"],
               "wall_time_s": 2600.0, "steps": last["step"]}
    write(os.path.join(out, "deposition.ndjson"), rows + [summary])
    write(os.path.join(out, "deposition.json"),
          [{"kind": "deposition", "name": "paper sample 6", "deposition": {"preset": 6}}])
    with open(os.path.join(out, "deposition.times"), "w") as f:
        f.write("1000.0 3600.5 0 fresh\n")
    return last


def d_of(eps, rng):
    d = 10 * eps * eps if eps < 0.1 else 2 * eps - 0.1
    return d


def oedometer(out, e_start, max_eps=0.6, rows_n=200):
    rng = random.Random(7)
    e0 = e_start
    h0 = 0.1353
    rows, events = [], []
    d_prev, broken_clusters, broken_if = 0.0, 0, 0
    for i in range(rows_n + 1):
        eps = max_eps * i / rows_n
        d = min(1.0, max(d_prev, d_of(eps, rng) + rng.uniform(-0.006, 0.006)))
        if eps == 0:
            d = 0.0
        d = round(d * N) / N                     # a whole number of clusters
        d_prev = d
        b = min(1.0, 0.35 * d + 0.2 * d * d)
        e = (1 + e0) * math.exp(-eps) - 1
        es = (e - (1 - d) * E0C) / (1 + (1 - d) * E0C)
        h = h0 * math.exp(-eps)
        t = (h0 - h) / 0.05
        sigma = 0.2e6 * (math.exp(3 * eps) - 1) + 15e6 * (eps / 0.6) ** 8 + 10.0
        rate = 0.05 / h
        rows.append({"type": "history", "step": 1000 * i, "time": t, "kinetic_energy": 1e-3,
                     "contacts": 2000, "bonds_broken_fraction": b, "clusters_broken_fraction": d,
                     "fragments": N, "axial_strain": eps, "axial_stress": sigma,
                     "bottom_stress": 0.9 * sigma, "sample_height": h, "void_ratio": e,
                     "void_ratio_star": es,
                     "inertial_number": rate * 0.02 * math.sqrt(2000 / sigma)})
        # events: new clusters first, then more interfaces, 4 bonds each
        target_c, target_if = round(d * N), round(b * 12 * N)
        while broken_if < target_if or broken_clusters < target_c:
            if broken_clusters < target_c:
                cl = broken_clusters
                broken_clusters += 1
            else:
                cl = broken_if % max(broken_clusters, 1)
            events.append({"type": "event", "event": "bond_break", "bonds_broken": 4, "cluster": cl,
                           "sector_a": broken_if % 12, "sector_b": (broken_if + 1) % 12,
                           "step": 1000 * i, "time": t, "fI_ratio": -1.0, "fII_ratio": 0.1})
            broken_if += 1
    recs = []
    for r in rows:
        recs.append(r)
        recs.extend(ev for ev in events if ev["step"] == r["step"])
    # a resumed run: a cut line, then rows 150.. once more
    cut = json.dumps(rows[min(160, len(rows) - 1)])[:40]
    recs.insert(len(recs) // 2, cut)
    if len(rows) > 160:
        recs.extend(rows[150:161])
    summary = {"type": "summary", "kind": "oedometer", "breakage_rate": 2.0,
               "final_stress": rows[-1]["axial_stress"], "wall_time_s": 5400.0,
               "steps": rows[-1]["step"], "e0": e0, "E0": E0C, "bonds": 48 * N}
    write(os.path.join(out, "oedometer.ndjson"), recs + [summary])
    write(os.path.join(out, "oedometer.json"),
          [{"kind": "oedometer", "name": "paper sample 6",
            "oedometer": {"sample": {"file": os.path.join(out, "deposition", "result.h5")}}}])
    with open(os.path.join(out, "oedometer.times"), "w") as f:
        f.write("4000.0 6000.0 130 fresh\n6000.0 9500.25 0 resume\n")


def check_svg(path):
    tree = ET.parse(path)                        # raises on malformed XML
    root = tree.getroot()
    ns = "{http://www.w3.org/2000/svg}"
    assert root.tag == ns + "svg", root.tag
    wdt, hgt = float(root.get("width")), float(root.get("height"))
    polylines = root.iter(ns + "polyline")
    n_poly, n_pts = 0, 0
    for pl in polylines:
        n_poly += 1
        for xy in pl.get("points").split():
            x, y = map(float, xy.split(","))
            assert math.isfinite(x) and math.isfinite(y), (path, xy)
            assert -1 <= x <= wdt + 1 and -1 <= y <= hgt + 1, (path, xy)
            n_pts += 1
    texts = [("".join(t.itertext())) for t in root.iter(ns + "text")]
    assert n_poly >= 1 and n_pts >= 2, (path, n_poly, n_pts)
    assert len(texts) >= 8, (path, texts)         # tick labels, axis labels, legend
    return n_poly, n_pts, texts


def run_report(out):
    p = subprocess.run([sys.executable, os.path.join(HERE, "report.py"), out],
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit("report.py failed (%d):\n%s%s" % (p.returncode, p.stdout, p.stderr))
    with open(os.path.join(out, "report.md")) as f:
        return f.read()


def main(argv):
    keep = argv[1] if len(argv) > 1 else None
    base = keep or tempfile.mkdtemp(prefix="sample6-selftest-")
    failures = []

    def expect(cond, what):
        print(("ok    " if cond else "FAIL  ") + what)
        if not cond:
            failures.append(what)

    try:
        # 1. full run
        full = os.path.join(base, "full")
        os.makedirs(full, exist_ok=True)
        last = deposition(full)
        oedometer(full, last["void_ratio"])
        md = run_report(full)
        m = re.search(r"Fitted breakage rate on eps_a in \[15 %, 40 %\]: ([0-9.]+)", md)
        expect(m is not None and abs(float(m.group(1)) - 2.0) < 0.05,
               "fitted breakage rate ~2 (%s)" % (m.group(1) if m else "none"))
        m = re.search(r"\| e \(this run\) vs \(1 \+ e0\) exp\(-eps_a\) - 1 \| ([^ |]+)", md)
        expect(m is not None and float(m.group(1)) < 1e-12, "e deviation is round-off (%s)" % (m and m.group(1)))
        m = re.search(r"\| e\* \(this run\) vs Eq\. 3\.3 with this run's d and the sample's E0 \| ([^ |]+)", md)
        expect(m is not None and float(m.group(1)) < 1e-12, "e* deviation with simulated d is round-off (%s)" % (m and m.group(1)))
        m = re.search(r"\| n \(clusters/m\^3\) \| ([0-9,]+) \| 158,800 \| ([-+0-9.]+) %", md)
        expect(m is not None and abs(float(m.group(1).replace(",", "")) - N / (AREA * 0.13535)) < 20,
               "n in the table (%s, %s %%)" % (m.group(1), m.group(2)) if m else "n in the table")
        expect("13.5 (h0)" in md or "| 13.5 (h0)" in md, "paper h0 in the table")
        expect("2 (fresh, resume)" in md, "oedometer wall time from two invocations")
        expect("1 unreadable lines skipped" in md, "the cut line is skipped")
        expect("11 repeated steps" in md, "the repeated rows are deduplicated")
        expect("Problems noticed" not in md, "no problems noticed for the complete synthetic run")
        m = re.search(r"At eps_a = 60 %: ([0-9.]+) MPa", md)
        expect(m is not None and 15 < float(m.group(1)) < 17, "stress at 60 %% (%s MPa)" % (m and m.group(1)))
        m = re.search(r"median ratio to the column ([0-9.]+)", md)
        expect(m is not None and abs(float(m.group(1)) - 1) < 0.05,
               "inertial number recomputed from the history (ratio %s)" % (m and m.group(1)))
        for name in ("fig_deposition", "fig_breakage", "fig_void_ratios", "fig_stress_strain",
                     "fig_inertial_number"):
            path = os.path.join(full, name + ".svg")
            try:
                n_poly, n_pts, texts = check_svg(path)
                expect(True, "%s.svg parses: %d polylines, %d points, %d texts" % (name, n_poly, n_pts, len(texts)))
            except (AssertionError, ET.ParseError, OSError) as err:
                expect(False, "%s.svg: %s" % (name, err))
        expect("![breakage](fig_breakage.svg)" in md, "report links the plots")

        # 2. an oedometer that stopped at 30 % and has no summary
        short = os.path.join(base, "short")
        os.makedirs(short, exist_ok=True)
        last = deposition(short)
        oedometer(short, last["void_ratio"], max_eps=0.3, rows_n=100)
        path = os.path.join(short, "oedometer.ndjson")
        with open(path) as f:
            lines = f.read().splitlines()[:-1]   # drop the summary
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
        md = run_report(short)
        expect("oedometer: no summary" in md, "short run: missing summary noticed")
        expect("inside the fit window" in md, "short run: truncated fit window noticed")
        expect("did not reach eps_a = 60 %" in md, "short run: 60 % not reached noticed")
        for name in ("fig_breakage", "fig_void_ratios", "fig_stress_strain"):
            try:
                check_svg(os.path.join(short, name + ".svg"))
                expect(True, "short run: %s.svg parses" % name)
            except (AssertionError, ET.ParseError, OSError) as err:
                expect(False, "short run: %s.svg: %s" % (name, err))

        # 3. a deposition alone (no preset: a trial)
        alone = os.path.join(base, "alone")
        os.makedirs(alone, exist_ok=True)
        deposition(alone)
        write(os.path.join(alone, "deposition.json"),
              [{"kind": "deposition", "deposition": {"clusters": 20, "mould_diameter": 0.08}}])
        md = run_report(alone)
        expect("Trial run" in md, "deposition alone: trial run flagged")
        expect("no oedometer history" in md, "deposition alone: missing oedometer noticed")
        check_svg(os.path.join(alone, "fig_deposition.svg"))
        expect(True, "deposition alone: fig_deposition.svg parses")
    finally:
        if keep is None:
            shutil.rmtree(base, ignore_errors=True)
        else:
            print("synthetic outputs kept in %s" % base)
    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

#!/usr/bin/env python3
"""Report of a sample-6 run (deposition + oedometer) against the paper.

Usage: python3 bench/sample6/report.py OUT_DIR

Reads OUT_DIR/deposition.ndjson and OUT_DIR/oedometer.ndjson (the stdout of
`dem run`: history rows, events, a final summary; progress lines are ignored),
and if present the spec files OUT_DIR/<phase>.json and the wall-clock lines
OUT_DIR/<phase>.times written by run.sh. Writes OUT_DIR/report.md and the SVG
plots fig_deposition.svg, fig_breakage.svg, fig_void_ratios.svg,
fig_stress_strain.svg and fig_inertial_number.svg.

Python 3 standard library only. Everything plotted is computed from the history
rows; the engine's summary values are only quoted beside them as a cross-check.
The paper gives no digitised curves: what is compared with it is Table 1 (numbers),
the breakage rate of 2 on [15 %, 40 %] (a number), Eq. 3.3 (a formula), and the
shape and end value of the stress-strain curve (in words).
"""

import json
import math
import os
import sys
import time
from xml.sax.saxutils import escape

# --------------------------------------------------------------------------
# The paper's numbers

# Table 1: No., shells, D (cm), h0 (cm), n (clusters/m^3), e*, e
TABLE1 = [
    (1, 1926, 35, 12.2, 164139, 0.579, 2.423),
    (2, 1579, 35, 10.1, 162717, 0.593, 2.453),
    (3, 1105, 35, 7.3, 156479, 0.656, 2.591),
    (4, 790, 35, 5.1, 160965, 0.610, 2.490),
    (5, 1047, 25, 13.1, 163068, 0.589, 2.445),
    (6, 203, 11, 13.5, 158800, 0.632, 2.538),
]
PAPER_RATE = 2.0                 # newly broken clusters (%) per % of axial strain, eps in [15 %, 40 %]
FIT_WINDOW = (0.15, 0.40)
PAPER_FINAL_STRESS_MPA = 18.17   # Fig. 6b: 35 x 12.2 cm sample (1926 shells) at eps_a = 60 %
PAPER_INERTIAL = 1e-4            # section 3.2: I of the order of 1e-4
QUASI_STATIC_I = 1e-3            # below it, strain-rate independent [22]

# Default shell (DESIGN.md section 2): envelope pi R_ext^2 L and solid volume of 12 sectors.
R_EXT, LENGTH, R_INT = 8.5e-3, 17e-3, 6.1e-3
V_SECTOR, SECTORS = 1.48321e-7, 12
V_ENVELOPE = math.pi * R_EXT ** 2 * LENGTH          # 3.85866e-6 m^3
V_SOLID = SECTORS * V_SECTOR                        # 1.77985e-6 m^3
E0_CLUSTER = V_ENVELOPE / V_SOLID - 1.0             # cluster void ratio used with Eq. 3.3
E0_PAPER_FORMULA = R_INT ** 2 / (R_EXT ** 2 - R_INT ** 2)   # the paper's ideal-tube E0
GRAIN_SIZE, DENSITY = 0.02, 2000.0                  # a and rho of the inertial number

COLORS = ["#1b7837", "#2166ac", "#b2182b", "#e08214", "#762a83", "#4d4d4d", "#35978f"]


# --------------------------------------------------------------------------
# Reading

def read_ndjson(path):
    """History rows (deduplicated by step, the last one kept, sorted), events,
    the last summary, and the number of unreadable lines."""
    run = {"path": path, "exists": os.path.exists(path), "history": [], "events": [],
           "summary": None, "bad_lines": 0, "duplicate_rows": 0, "lines": 0}
    if not run["exists"]:
        return run
    by_step, order, events, seen = {}, 0, [], set()
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            run["lines"] += 1
            try:
                rec = json.loads(line)
            except ValueError:
                run["bad_lines"] += 1       # e.g. the last line of an interrupted run
                continue
            if not isinstance(rec, dict):
                run["bad_lines"] += 1
                continue
            kind = rec.get("type")
            if kind == "history":
                key = rec.get("step", order)
                if key in by_step:
                    run["duplicate_rows"] += 1
                by_step[key] = (order, rec)
                order += 1
            elif kind == "event":
                key = (rec.get("event"), rec.get("step"), rec.get("cluster"),
                       rec.get("sector_a"), rec.get("sector_b"))
                if key not in seen:         # a resumed run may repeat events
                    seen.add(key)
                    events.append(rec)
            elif kind == "summary":
                run["summary"] = rec
    keys = sorted(by_step, key=lambda k: (_num(k), by_step[k][0]))
    run["history"] = [by_step[k][1] for k in keys]
    run["events"] = events
    return run


def _num(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.inf


def read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def read_times(path):
    """run.sh's lines 'start end rc mode': total wall time, invocations, modes."""
    total, calls, modes = 0.0, 0, []
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                parts = line.split()
                if len(parts) >= 2:
                    try:
                        total += float(parts[1]) - float(parts[0])
                    except ValueError:
                        continue
                    calls += 1
                    modes.append(parts[3] if len(parts) > 3 else "?")
    except OSError:
        return None
    return {"wall_s": total, "calls": calls, "modes": modes}


def col(rows, name):
    """The column as floats (None where missing or not finite), or None if absent."""
    if not any(name in r for r in rows):
        return None
    out = []
    for r in rows:
        v = r.get(name)
        try:
            v = float(v)
            out.append(v if math.isfinite(v) else None)
        except (TypeError, ValueError):
            out.append(None)
    return out


def pairs(xs, ys):
    if xs is None or ys is None:
        return []
    return [(x, y) for x, y in zip(xs, ys) if x is not None and y is not None]


# --------------------------------------------------------------------------
# Numbers

def linfit(points):
    """Least squares y = a x + b: (a, b, r2, n), or None with fewer than 2 distinct x."""
    n = len(points)
    if n < 2:
        return None
    mx = sum(p[0] for p in points) / n
    my = sum(p[1] for p in points) / n
    sxx = sum((p[0] - mx) ** 2 for p in points)
    if sxx <= 0:
        return None
    sxy = sum((p[0] - mx) * (p[1] - my) for p in points)
    syy = sum((p[1] - my) ** 2 for p in points)
    a = sxy / sxx
    b = my - a * mx
    r2 = (sxy * sxy / (sxx * syy)) if syy > 0 else 1.0
    return a, b, r2, n


def interp_at(points, x):
    """y at the first crossing of x by the (x, y) sequence, None if never reached."""
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        if (x0 - x) * (x1 - x) <= 0 and x1 != x0:
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0)
        if x0 == x:
            return y0
    if points and points[-1][0] == x:
        return points[-1][1]
    return None


def first_x_where(points, threshold):
    """x of the first point whose y >= threshold."""
    for x, y in points:
        if y >= threshold:
            return x
    return None


def rel(a, b):
    if a is None or b in (None, 0):
        return None
    return (a - b) / b


def median(values):
    v = sorted(values)
    if not v:
        return None
    m = len(v) // 2
    return v[m] if len(v) % 2 else 0.5 * (v[m - 1] + v[m])


def fmt(v, digits=4, pct=False, signed=False):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if pct:
        return ("%+.2f %%" if signed else "%.2f %%") % (100 * v)
    if isinstance(v, int) and not isinstance(v, bool):
        return "{:,}".format(v)
    if 1e4 <= abs(v) < 1e9 and not signed:
        return "{:,.0f}".format(v)
    if v != 0 and (abs(v) >= 1e6 or abs(v) < 1e-3):
        return ("%+.*e" if signed else "%.*e") % (max(digits - 1, 1), v)
    return ("%+.*g" if signed else "%.*g") % (digits, v)


def fmt_s(seconds):
    if seconds is None:
        return "–"
    if seconds < 120:
        return "%.1f s" % seconds
    if seconds < 7200:
        return "%.1f min" % (seconds / 60)
    return "%.2f h" % (seconds / 3600)


# --------------------------------------------------------------------------
# SVG plots (hand-written: axes, ticks with labels, legend, polylines)

def nice_ticks(lo, hi, target=6):
    if hi < lo:
        lo, hi = hi, lo
    if hi == lo:
        d = abs(lo) * 0.1 or 1.0
        lo, hi = lo - d, hi + d
    raw = (hi - lo) / target
    mag = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 2.5, 5, 10):
        step = m * mag
        if step >= raw:
            break
    first = math.floor(lo / step + 1e-9) * step
    last = math.ceil(hi / step - 1e-9) * step
    ticks, k = [], 0
    while first + k * step <= last + step * 1e-9:
        ticks.append(first + k * step)
        k += 1
    return ticks, step


def tick_label(v, step):
    if abs(v) < step * 1e-6:
        return "0"
    if abs(v) >= 1e5 or abs(v) < 1e-3:
        return "%g" % v
    decimals = max(0, -int(math.floor(math.log10(step) + 1e-9)))
    if abs(step * 10 ** decimals - round(step * 10 ** decimals)) > 1e-6:
        decimals += 1                           # steps like 0.25
    return "%.*f" % (decimals, v)


def log_label(k):
    return '10<tspan dy="-5" font-size="9">%d</tspan>' % k


def _decimate(pts, limit=2500):
    """At most ~2 x limit points: per bucket of indices the min and max y, in order."""
    if len(pts) <= 2 * limit:
        return pts
    size = int(math.ceil(len(pts) / limit))
    out = []
    for i in range(0, len(pts), size):
        chunk = pts[i:i + size]
        lo = min(range(len(chunk)), key=lambda j: chunk[j][1])
        hi = max(range(len(chunk)), key=lambda j: chunk[j][1])
        for j in sorted({0, lo, hi, len(chunk) - 1}):
            out.append(chunk[j])
    return out


_clip_ids = [0]


def plot_panel(series, x0, y0, width, height, xlabel, ylabel, title=None,
               logy=False, xlim=None, ylim=None, legend="auto", hlines=()):
    """One panel as an SVG group, its outer box at (x0, y0) of size width x height.

    series: dicts with x, y (lists, None = gap), label, color, dash (SVG
    dasharray or None), width; hlines: (y, label, color, dash) reference lines."""
    ml, mr, mt, mb = 70, 18, 30 if title else 14, 48
    pw, ph = width - ml - mr, height - mt - mb
    left, top = x0 + ml, y0 + mt

    def finite(v):
        return v is not None and math.isfinite(v) and (not logy or v > 0)

    def finite_x(v):
        return v is not None and math.isfinite(v)

    data = []
    for s in series:
        pts = [(x, y) for x, y in zip(s["x"], s["y"]) if finite_x(x) and finite(y)]
        data.append(pts)
    allx = [p[0] for pts in data for p in pts]
    ally = [p[1] for pts in data for p in pts] + [h[0] for h in hlines if finite(h[0])]
    if xlim is None:
        xlim = (min(allx), max(allx)) if allx else (0.0, 1.0)
    if ylim is None:
        ylim = (min(ally), max(ally)) if ally else ((1e-3, 1.0) if logy else (0.0, 1.0))
    xticks, xstep = nice_ticks(*xlim)
    xmin, xmax = xticks[0], xticks[-1]
    if logy:
        klo = math.floor(math.log10(ylim[0]))
        khi = math.ceil(math.log10(ylim[1]))
        if khi == klo:
            khi += 1
        while khi - klo > 12:                   # keep labels readable
            klo += 1
        ymin, ymax = 10.0 ** klo, 10.0 ** khi
        yticks = [10.0 ** k for k in range(klo, khi + 1)]
    else:
        yticks, ystep = nice_ticks(*ylim)
        ymin, ymax = yticks[0], yticks[-1]

    def px(x):
        return left + (x - xmin) / (xmax - xmin) * pw

    def py(y):
        if logy:
            f = (math.log10(y) - math.log10(ymin)) / (math.log10(ymax) - math.log10(ymin))
        else:
            f = (y - ymin) / (ymax - ymin)
        return top + ph - f * ph

    _clip_ids[0] += 1
    clip = "clip%d" % _clip_ids[0]
    g = ['<g font-family="sans-serif" font-size="11">',
         '<clipPath id="%s"><rect x="%.1f" y="%.1f" width="%.1f" height="%.1f"/></clipPath>'
         % (clip, left, top, pw, ph),
         '<rect x="%.1f" y="%.1f" width="%.1f" height="%.1f" fill="white" stroke="#333"/>'
         % (left, top, pw, ph)]
    if title:
        g.append('<text x="%.1f" y="%.1f" font-size="13" text-anchor="middle">%s</text>'
                 % (left + pw / 2, y0 + 18, escape(title)))
    # grid and ticks
    for t in xticks:
        X = px(t)
        g.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="#e6e6e6"/>' % (X, top, X, top + ph))
        g.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="#333"/>' % (X, top + ph, X, top + ph + 5))
        g.append('<text x="%.1f" y="%.1f" text-anchor="middle">%s</text>'
                 % (X, top + ph + 18, escape(tick_label(t, xstep))))
    for t in yticks:
        Y = py(t)
        g.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="#e6e6e6"/>' % (left, Y, left + pw, Y))
        g.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="#333"/>' % (left - 5, Y, left, Y))
        label = log_label(int(round(math.log10(t)))) if logy else escape(tick_label(t, ystep))
        g.append('<text x="%.1f" y="%.1f" text-anchor="end">%s</text>' % (left - 8, Y + 4, label))
    if logy:
        for k in range(int(round(math.log10(ymin))), int(round(math.log10(ymax)))):
            for m in range(2, 10):
                Y = py(m * 10.0 ** k)
                g.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="#333"/>'
                         % (left - 3, Y, left, Y))
    g.append('<text x="%.1f" y="%.1f" font-size="12" text-anchor="middle">%s</text>'
             % (left + pw / 2, top + ph + 38, escape(xlabel)))
    g.append('<text x="%.1f" y="%.1f" font-size="12" text-anchor="middle" '
             'transform="rotate(-90 %.1f %.1f)">%s</text>'
             % (x0 + 16, top + ph / 2, x0 + 16, top + ph / 2, escape(ylabel)))
    # reference lines, then the curves
    entries = []
    for y, label, color, dash in hlines:
        if finite(y) and ymin <= y <= ymax:
            Y = py(y)
            g.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="%s" stroke-width="1.2"%s/>'
                     % (left, Y, left + pw, Y, color,
                        ' stroke-dasharray="%s"' % dash if dash else ""))
            entries.append((label, color, dash, 1.2))
    for s, pts in zip(series, data):
        color = s.get("color", "#000")
        dash = s.get("dash")
        lw = s.get("width", 1.8)
        # break the line at gaps (None in the input)
        segs, cur = [], []
        for x, y in zip(s["x"], s["y"]):
            if finite_x(x) and finite(y):
                cur.append((x, y))
            elif cur:
                segs.append(cur)
                cur = []
        if cur:
            segs.append(cur)
        for seg in segs:
            seg = _decimate(seg)
            coords = " ".join("%.2f,%.2f" % (px(x), py(y)) for x, y in seg)
            g.append('<polyline clip-path="url(#%s)" fill="none" stroke="%s" stroke-width="%.1f"'
                     ' stroke-linejoin="round"%s points="%s"/>'
                     % (clip, color, lw, ' stroke-dasharray="%s"' % dash if dash else "", coords))
        if s.get("label"):
            entries.append((s["label"], color, dash, lw))
    # legend in the emptiest corner
    if entries and legend:
        lw_box = 26 + 6.2 * max(len(e[0]) for e in entries)
        lh_box = 8 + 16 * len(entries)
        corners = {"top-left": (left + 8, top + 8), "top-right": (left + pw - 8 - lw_box, top + 8),
                   "bottom-right": (left + pw - 8 - lw_box, top + ph - 8 - lh_box),
                   "bottom-left": (left + 8, top + ph - 8 - lh_box)}
        if legend == "auto":
            def crowd(c):
                bx, by = corners[c]
                return sum(1 for pts in data for x, y in pts
                           if xmin <= x <= xmax and ymin <= y <= ymax
                           and bx <= px(x) <= bx + lw_box and by <= py(y) <= by + lh_box)
            legend = min(("top-left", "top-right", "bottom-right", "bottom-left"), key=crowd)
        bx, by = corners[legend]
        g.append('<rect x="%.1f" y="%.1f" width="%.1f" height="%.1f" fill="white" '
                 'fill-opacity="0.9" stroke="#999"/>' % (bx, by, lw_box, lh_box))
        for i, (label, color, dash, lw) in enumerate(entries):
            Y = by + 12 + 16 * i
            g.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="%s" stroke-width="%.1f"%s/>'
                     % (bx + 5, Y, bx + 21, Y, color, lw,
                        ' stroke-dasharray="%s"' % dash if dash else ""))
            g.append('<text x="%.1f" y="%.1f">%s</text>' % (bx + 25, Y + 4, escape(label)))
    g.append("</g>")
    return "\n".join(g)


def svg_figure(path, panels, width=760, panel_height=380, title=None):
    """Panels (keyword dicts of plot_panel) stacked vertically into one SVG file."""
    head = 28 if title else 0
    height = head + panel_height * len(panels)
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" viewBox="0 0 %d %d">'
             % (width, height, width, height),
             '<rect width="100%" height="100%" fill="white"/>']
    if title:
        parts.append('<text x="%d" y="19" font-family="sans-serif" font-size="14" '
                     'font-weight="bold" text-anchor="middle">%s</text>' % (width // 2, escape(title)))
    for i, p in enumerate(panels):
        parts.append(plot_panel(x0=0, y0=head + i * panel_height, width=width,
                                height=panel_height, **p))
    parts.append("</svg>")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(parts) + "\n")


# --------------------------------------------------------------------------
# The report

def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    out = argv[1]
    if not os.path.isdir(out):
        print("report.py: %s is not a directory" % out, file=sys.stderr)
        return 2
    dep = read_ndjson(os.path.join(out, "deposition.ndjson"))
    oed = read_ndjson(os.path.join(out, "oedometer.ndjson"))
    dep_spec = read_json(os.path.join(out, "deposition.json"))
    oed_spec = read_json(os.path.join(out, "oedometer.json"))
    dep_times = read_times(os.path.join(out, "deposition.times"))
    oed_times = read_times(os.path.join(out, "oedometer.times"))
    if not dep["history"] and not oed["history"]:
        print("report.py: no history rows in %s/deposition.ndjson or oedometer.ndjson" % out,
              file=sys.stderr)
        return 1
    md = []
    notes = []          # problems found on the way, listed at the end
    w = md.append
    ds = dep["summary"] or {}
    os_ = oed["summary"] or {}

    # which Table 1 row to compare with
    preset = None
    if isinstance(dep_spec, dict):
        preset = (dep_spec.get("deposition") or {}).get("preset")
    row = next((r for r in TABLE1 if r[0] == preset), None)
    paper_row = row or TABLE1[5]
    custom_shell = isinstance(dep_spec, dict) and bool(dep_spec.get("shell"))

    w("# Paper sample %d: deposition and oedometer against Stasiak et al." % paper_row[0])
    w("")
    w("Generated %s by `bench/sample6/report.py` from `%s`." %
      (time.strftime("%Y-%m-%d %H:%M"), os.path.abspath(out)))
    if ds.get("engine_version") or os_.get("engine_version"):
        w("Engine: %s." % (os_.get("engine_version") or ds.get("engine_version")))
    w("")
    if row is None:
        w("> **Trial run:** the deposition spec has no Table 1 preset (%s), so the comparison "
          "with sample 6 below is indicative only: a different mould or number of shells "
          "changes n, e and e* (Table 1 itself shows the sample-size effect)." %
          ("preset %r" % preset if preset is not None else "none"))
        w("")
    if custom_shell:
        w("> **Note:** the spec changes the `shell` geometry; the cluster volumes used here "
          "(E0, e and e* from n) are the default shell's and do not apply as such.")
        w("")
    w("**What is compared.** Table 1 (n, e, e* of the deposited sample: numbers); the breakage "
      "rate of Fig. 8 (the text gives 2 %/% on eps_a in [15 %, 40 %]: a number); Eq. 3.3 "
      "(a formula: e(eps_a) and e*(d)), as in Fig. 11; the inertial number (section 3.2: "
      "of the order of 1e-4).")
    w("")
    w("**What cannot be compared.** The paper's curves (Figs. 7-11) are not digitised, so "
      "no curve is overlaid on a paper curve: the stress-strain curve (Fig. 7) is compared "
      "in words (its shape, and the 18.17 MPa at 60 % quoted for the largest sample in "
      "Fig. 6b), and the breakage and void-ratio curves only through the rate and Eq. 3.3. "
      "The paper ran each size once; one run here says nothing about scatter between "
      "depositions (Fig. 5 shows it for n).")
    w("")

    # ---------------- deposition ----------------
    w("## 1. Deposited sample (Table 1)")
    w("")
    dh = dep["history"]
    n_sim = e_sim = es_sim = h_sim = None
    if dh:
        last = dh[-1]
        n_sim = _f(last.get("number_density"))
        e_sim = _f(last.get("void_ratio"))
        es_sim = _f(last.get("void_ratio_star"))
        h_sim = _f(last.get("packing_height"))
    else:
        notes.append("no deposition history (%s)" % ("file missing" if not dep["exists"]
                                                      else "no history rows"))
    E0_sample = None      # (1 + e)/(1 + e*) - 1 of the intact deposited sample: exact volumes
    if e_sim is not None and es_sim is not None and dh and not _f(dh[-1].get("clusters_broken_fraction")):
        E0_sample = (1 + e_sim) / (1 + es_sim) - 1
    mould = _f(ds.get("mould_diameter"))
    if mould is None and isinstance(dep_spec, dict):
        mould = _f((dep_spec.get("deposition") or {}).get("mould_diameter"))
    shells = ds.get("shells")
    if shells is None and n_sim and h_sim and mould:
        shells = round(n_sim * math.pi * mould ** 2 / 4 * h_sim)
        notes.append("shells not in the deposition summary: %d estimated from n x volume" % shells)
    mean = [sum(r[i] for r in TABLE1) / len(TABLE1) for i in (4, 5, 6)]
    lo = [min(r[i] for r in TABLE1) for i in (4, 5, 6)]
    hi = [max(r[i] for r in TABLE1) for i in (4, 5, 6)]
    w("Final row of the deposition history beside Table 1 (sample %d: %d shells, "
      "D x h0 = %g x %g cm) and the mean of the six samples (their range in brackets):" %
      (paper_row[0], paper_row[1], paper_row[2], paper_row[3]))
    w("")
    w("| | this run | paper sample %d | difference | mean of Table 1 (min - max) | difference to mean |"
      % paper_row[0])
    w("|---|---|---|---|---|---|")
    w("| shells | %s | %d | | | |" % (fmt(shells) if shells is not None else "–", paper_row[1]))
    w("| D (cm) | %s | %g | %s | | |" % (fmt(mould * 100 if mould else None), paper_row[2],
                                       fmt(rel(mould * 100 if mould else None, paper_row[2]), pct=True, signed=True)))
    w("| packing height h (cm) | %s | %g (h0) | %s | | |" %
      (fmt(h_sim * 100 if h_sim else None), paper_row[3],
       fmt(rel(h_sim * 100 if h_sim else None, paper_row[3]), pct=True, signed=True)))
    for label, v, i in (("n (clusters/m^3)", n_sim, 0), ("e*", es_sim, 1), ("e", e_sim, 2)):
        pv = paper_row[4 + i]
        w("| %s | %s | %s | %s | %s (%s - %s) | %s |" %
          (label, fmt(v, 6), fmt(pv, 6), fmt(rel(v, pv), pct=True, signed=True),
           fmt(mean[i], 6), fmt(lo[i], 6), fmt(hi[i], 6), fmt(rel(v, mean[i]), pct=True, signed=True)))
    w("")
    if n_sim:
        e_n = 1 / (n_sim * V_SOLID) - 1
        es_n = 1 / (n_sim * V_ENVELOPE) - 1
        w("For an intact sample e and e* follow from n alone: e = 1/(n V_s) - 1 = %s and "
          "e* = 1/(n pi R_ext^2 L) - 1 = %s with the default shell (V_s = %.5e m^3, "
          "pi R_ext^2 L = %.5e m^3); the history gives %s and %s (differences %s, %s). "
          "Table 1 obeys the same relation (sample 6: %s and %s), so matching n is the "
          "whole of matching this table." %
          (fmt(e_n, 6), fmt(es_n, 6), V_SOLID, V_ENVELOPE, fmt(e_sim, 6), fmt(es_sim, 6),
           fmt(_sub(e_sim, e_n), 3, signed=True), fmt(_sub(es_sim, es_n), 3, signed=True),
           fmt(1 / (paper_row[4] * V_SOLID) - 1, 4), fmt(1 / (paper_row[4] * V_ENVELOPE) - 1, 4)))
        w("")
    if ds:
        diffs = []
        for key, v in (("number_density", n_sim), ("void_ratio", e_sim),
                       ("void_ratio_star", es_sim), ("packing_height", h_sim)):
            sv = _f(ds.get(key))
            if sv is not None and v is not None:
                diffs.append("%s %s (history %s)" % (key, fmt(sv, 6), fmt(v, 6)))
        if diffs:
            w("Deposition summary, for cross-checking: " + "; ".join(diffs) + ".")
            w("")
    dep_breaks = len(dep["events"])
    if dh:
        d_end = _f(dh[-1].get("clusters_broken_fraction"))
        w("Bond breaks during the deposition (bonds are unbreakable there, paper section 3.1): "
          "%d events, final broken-cluster fraction %s." % (dep_breaks, fmt(d_end)))
        w("")
        if dep_breaks or (d_end or 0) > 0:
            notes.append("bonds broke during the deposition")

    # deposition figure
    t = col(dh, "time")
    ke = col(dh, "kinetic_energy")
    hp = col(dh, "packing_height")
    if dh and t:
        panels = [dict(series=[dict(x=t, y=ke or [], label="kinetic energy", color=COLORS[1])],
                       xlabel="time (s)", ylabel="kinetic energy (J)", logy=True,
                       title="Deposition: kinetic energy (log scale)")]
        if hp:
            panels.append(dict(series=[dict(x=t, y=[v * 100 if v is not None else None for v in hp],
                                            label="packing height (this run)", color=COLORS[0])],
                               hlines=[(paper_row[3], "paper h0 = %g cm (Table 1)" % paper_row[3],
                                        "#000", "6 4")],
                               xlabel="time (s)", ylabel="packing height (cm)",
                               title="Deposition: packing height"))
        svg_figure(os.path.join(out, "fig_deposition.svg"), panels, panel_height=330)
        w("![deposition](fig_deposition.svg)")
        w("")
        if ds:
            w("Deposition summary: at rest %s (kinetic energy threshold %s J), stopped at t = %s s "
              "after %s steps." % ({True: "yes", False: "no"}.get(ds.get("at_rest"), "–"), fmt(_f(ds.get("rest_threshold_J")), 3),
                                   fmt(_f(ds.get("time")), 4), fmt(ds.get("steps"))))
            w("")
            if ds.get("at_rest") is False:
                notes.append("the deposition stopped before the sample was at rest")
        ke_pos = [v for v in (ke or []) if v is not None and v > 0]
        if ke_pos:
            w("Kinetic energy: from %s J (max) to %s J at the end (t = %s s, %d history rows)." %
              (fmt(max(ke_pos), 3), fmt(ke[-1], 3) if ke[-1] is not None else "–",
               fmt(t[-1], 4), len(dh)))
            w("")

    # ---------------- oedometer ----------------
    oh = oed["history"]
    eps = col(oh, "axial_strain")
    res = {}
    if not oh or eps is None:
        w("## 2. Oedometer")
        w("")
        w("No oedometer history%s: sections 2-4 are empty." %
          (" (no file %s)" % oed["path"] if not oed["exists"] else ""))
        w("")
        notes.append("no oedometer history")
    else:
        res = oedometer_sections(w, notes, out, oh, oed, os_, eps, paper_row, ds, shells, E0_sample)

    # ---------------- cost ----------------
    w("## 5. Cost, steps, inertial number")
    w("")
    w("| phase | wall time (run.sh, date +%s.%N) | invocations | engine summary wall_time_s | steps | steps/s | simulated time (s) | history rows |")
    w("|---|---|---|---|---|---|---|---|")
    for name, run, times in (("deposition", dep, dep_times), ("oedometer", oed, oed_times)):
        s = run["summary"] or {}
        steps = s.get("steps")
        if steps is None and run["history"]:
            steps = run["history"][-1].get("step")
        wall = _f(s.get("wall_time_s"))
        sps = _f(s.get("steps_per_second"))
        if sps is None and steps and wall:
            sps = steps / wall
        t_end = _f(run["history"][-1].get("time")) if run["history"] else None
        w("| %s | %s | %s | %s | %s | %s | %s | %d |" %
          (name, fmt_s(times["wall_s"]) if times else "–",
           "%d (%s)" % (times["calls"], ", ".join(times["modes"])) if times else "–",
           fmt_s(wall), fmt(int(steps)) if steps is not None else "–",
           fmt(sps, 3), fmt(t_end, 4), len(run["history"])))
    w("")
    if res.get("inertial"):
        w(res["inertial"])
        w("")

    # ---------------- summary cross-check and problems ----------------
    w("## 6. Data and checks")
    w("")
    for name, run in (("deposition", dep), ("oedometer", oed)):
        if not run["exists"]:
            continue
        w("- `%s`: %d lines, %d history rows, %d events, summary %s%s%s." %
          (os.path.basename(run["path"]), run["lines"], len(run["history"]), len(run["events"]),
           "present" if run["summary"] else "**missing** (the run did not finish)",
           ", %d unreadable lines skipped" % run["bad_lines"] if run["bad_lines"] else "",
           ", %d repeated steps (resumed run: the last row kept)" % run["duplicate_rows"]
           if run["duplicate_rows"] else ""))
        if not run["summary"]:
            notes.append("%s: no summary (unfinished run)" % name)
    for name, spec in (("deposition", dep_spec), ("oedometer", oed_spec)):
        if spec is not None:
            w("- `%s.json`: `%s`" % (name, json.dumps(spec, separators=(",", ":"))))
    if notes:
        w("")
        w("Problems noticed:")
        w("")
        for n in notes:
            w("- " + n)
    w("")
    with open(os.path.join(out, "report.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(md))
    print("report.py: wrote %s" % os.path.join(out, "report.md"))
    return 0


def _f(v):
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _sub(a, b):
    return None if a is None or b is None else a - b


def oedometer_sections(w, notes, out, oh, oed, os_, eps, paper_row, ds, shells, E0_sample):
    res = {}
    d = col(oh, "clusters_broken_fraction")
    b = col(oh, "bonds_broken_fraction")
    e = col(oh, "void_ratio")
    es = col(oh, "void_ratio_star")
    sa = col(oh, "axial_stress")
    sb = col(oh, "bottom_stress")
    inr = col(oh, "inertial_number")
    tt = col(oh, "time")
    eps_max = max((x for x in eps if x is not None), default=None)

    # ---- breakage
    w("## 2. Breakage (Fig. 8)")
    w("")
    dp = pairs(eps, d)
    bp = pairs(eps, b)
    win = [p for p in dp if FIT_WINDOW[0] <= p[0] <= FIT_WINDOW[1]]
    fit = linfit(win)
    bfit = linfit([p for p in bp if FIT_WINDOW[0] <= p[0] <= FIT_WINDOW[1]])
    series = [dict(x=eps, y=d or [], label="broken clusters d = N_broken/N", color=COLORS[0], width=2.2),
              dict(x=eps, y=b or [], label="broken bonds (fraction)", color=COLORS[1])]
    if fit:
        a, c, r2, n = fit
        x_lo = min(p[0] for p in win)
        x_hi = max(p[0] for p in win)
        xm = 0.5 * (x_lo + x_hi)
        ym = a * xm + c
        series.append(dict(x=[x_lo, x_hi], y=[a * x_lo + c, a * x_hi + c],
                           label="fit on [15 %%, 40 %%]: slope %.3f" % a, color=COLORS[2], width=2.0))
        series.append(dict(x=[x_lo, x_hi], y=[ym + PAPER_RATE * (x_lo - xm), ym + PAPER_RATE * (x_hi - xm)],
                           label="paper: slope 2 through the same mid point", color="#000",
                           dash="7 4", width=1.6))
    svg_figure(os.path.join(out, "fig_breakage.svg"),
               [dict(series=series, xlabel="axial strain eps_a = ln(h0/h)",
                     ylabel="fraction broken", ylim=(0, 1), legend="bottom-right",
                     title="Breakage against axial strain (paper Fig. 8)")])
    w("![breakage](fig_breakage.svg)")
    w("")
    if fit:
        a, c, r2, n = fit
        res["rate"] = a
        w("**Fitted breakage rate on eps_a in [%.0f %%, %.0f %%]: %.3f** (least squares over %d "
          "history rows, R^2 = %.4f; covering eps_a %.3f to %.3f). The paper: 2 (independent of the "
          "sample size), so the difference is %s. The engine's summary `breakage_rate`: %s. "
          "Broken-bond fraction on the same window: slope %s." %
          (100 * FIT_WINDOW[0], 100 * FIT_WINDOW[1], a, n, r2, min(p[0] for p in win),
           max(p[0] for p in win), fmt(rel(a, PAPER_RATE), pct=True, signed=True),
           fmt(_f(os_.get("breakage_rate"))), fmt(bfit[0]) if bfit else "–"))
        if max(p[0] for p in win) < FIT_WINDOW[1] - 0.01:
            notes.append("the oedometer stopped at eps_a = %.3f, inside the fit window" % eps_max)
    else:
        w("No breakage rate: fewer than two history rows with eps_a in [%.2f, %.2f] "
          "(the run reached eps_a = %s)." % (FIT_WINDOW[0], FIT_WINDOW[1], fmt(eps_max)))
        notes.append("no breakage fit (strain window not reached)")
    w("")
    marks = []
    for level in (0.1, 0.5, 0.9, 0.99, 1.0):
        x = first_x_where(dp, level - 1e-12)
        marks.append("d >= %g at eps_a = %s" % (level, fmt(x, 3) if x is not None else "not reached"))
    w("Milestones: " + "; ".join(marks) + ". The paper: all clusters broken once eps_a >= 50 %.")
    w("")
    if d and d[-1] is not None and oed["events"]:
        bonds_total = _f(os_.get("bonds")) or (48 * shells if shells else None)
        broken_bonds = sum(_f(ev.get("bonds_broken")) or 4 for ev in oed["events"])
        clusters_hit = len({ev.get("cluster") for ev in oed["events"]})
        txt = "Events: %d interface breaks touching %d clusters" % (len(oed["events"]), clusters_hit)
        if shells:
            txt += " (d from events %s, history %s)" % (fmt(clusters_hit / shells), fmt(d[-1]))
        if bonds_total and b and b[-1] is not None:
            txt += "; broken bonds from events %s, history %s" % (
                fmt(broken_bonds / bonds_total), fmt(b[-1]))
        w(txt + ".")
        w("")

    # ---- void ratios
    w("## 3. Void ratios and Eq. 3.3 (Figs. 9, 11)")
    w("")
    ep = [(x, y) for x, y in pairs(eps, e)]
    if ep:
        x0, y0 = ep[0]
        e0 = (1 + y0) * math.exp(x0) - 1    # = e at the first row when it is at eps_a = 0
        rows = [(x, ee, ess, dd) for x, ee, ess, dd in zip(eps, e, es or [None] * len(eps), d or [None] * len(eps))
                if x is not None and ee is not None]
        e_eq = [(1 + e0) * math.exp(-x) - 1 for x, _, _, _ in rows]
        dev_e = max((abs(ee - q), x) for (x, ee, _, _), q in zip(rows, e_eq))
        xs = [r[0] for r in rows]
        first = rows[0]
        E0_impl = ((1 + first[1]) / (1 + first[2]) - 1) if first[2] is not None and (first[3] or 0) == 0 else None
        E0_exact = E0_sample if E0_sample is not None else E0_impl

        def estar(ee, dd, E0=E0_CLUSTER):
            return (ee - (1 - dd) * E0) / (1 + (1 - dd) * E0)

        def deviation(model):
            return [(abs(r[2] - q), r[0]) for r, q in zip(rows, model) if r[2] is not None and q is not None]
        es_sim_d = [estar(q, r[3]) if r[3] is not None else None for r, q in zip(rows, e_eq)]
        es_lin = [estar(q, min(1.0, max(0.0, 2 * r[0]))) for r, q in zip(rows, e_eq)]
        dev_sd = deviation(es_sim_d)
        dev_sx = deviation([estar(q, r[3], E0_exact) if r[3] is not None else None
                            for r, q in zip(rows, e_eq)]) if E0_exact is not None else []
        dev_lin = deviation(es_lin)
        series = [dict(x=xs, y=[r[1] / e0 for r in rows], label="e/e0 this run", color=COLORS[0], width=3.0),
                  dict(x=xs, y=[q / e0 for q in e_eq], label="e/e0 Eq. 3.3", color="#000", width=1.2),
                  dict(x=xs, y=[r[2] / e0 if r[2] is not None else None for r in rows],
                       label="e*/e0 this run", color=COLORS[0], dash="8 4", width=3.0),
                  dict(x=xs, y=[q / e0 if q is not None else None for q in es_sim_d],
                       label="e*/e0 Eq. 3.3, d of this run", color=COLORS[3], dash="2 3", width=1.6),
                  dict(x=xs, y=[q / e0 for q in es_lin],
                       label="e*/e0 Eq. 3.3, d = 2 eps_a (paper)", color="#000", dash="8 4", width=1.2)]
        svg_figure(os.path.join(out, "fig_void_ratios.svg"),
                   [dict(series=series, xlabel="axial strain eps_a = ln(h0/h)",
                         ylabel="normalised void ratio", ylim=(0, 1), legend="auto",
                         title="Normalised void ratios against axial strain (paper Fig. 11)")])
        w("![void ratios](fig_void_ratios.svg)")
        w("")
        w("Solid: e/e0, dashed: e*/e0, as in Fig. 11; green: this run, black: Eq. 3.3 (e from e0 "
          "and eps_a; e* with the paper's d = 2 eps_a, capped at 1), orange dotted: Eq. 3.3 with "
          "the d of this run. The green and black e curves lie on each other (the paper shifted "
          "its green curve to show it).")
        w("")
        w("e0 = %s (first oedometer row; the deposition ended at e = %s). Eq. 3.3 is drawn with "
          "E0 = pi R_ext^2 L / V_s,cluster - 1 = %.5f (default shell, volumes to 6 digits; the "
          "paper's ideal-tube R_int^2/(R_ext^2 - R_int^2) = %.4f ignores the rounded edges, the "
          "volumetric E0 is the one consistent with e* as defined and with Table 1). The sample's "
          "own E0 = (1 + e)/(1 + e*) - 1 of an intact state: %s from the end of the deposition, %s "
          "from the first oedometer row; the oedometer summary: E0 = %s, e0 = %s." %
          (fmt(e0, 6), fmt(_f(ds.get("void_ratio")), 6), E0_CLUSTER, E0_PAPER_FORMULA,
           fmt(E0_sample, 7), fmt(E0_impl, 7), fmt(_f(os_.get("E0")), 7), fmt(_f(os_.get("e0")), 6)))
        w("")
        w("| comparison | max abs deviation | at eps_a | meaning |")
        w("|---|---|---|---|")
        w("| e (this run) vs (1 + e0) exp(-eps_a) - 1 | %s | %.3f | purely geometric: round-off expected |"
          % (fmt(dev_e[0], 3), dev_e[1]))
        if dev_sx:
            m, at = max(dev_sx)
            w("| e* (this run) vs Eq. 3.3 with this run's d and the sample's E0 | %s | %.3f | an identity "
              "(V* = (1 - d) N E0 V_s,cluster): round-off expected |" % (fmt(m, 3), at))
        if dev_sd:
            m, at = max(dev_sd)
            w("| e* (this run) vs Eq. 3.3 with this run's d and E0 = %.5f | %s | %.3f | the same with "
              "6-digit volumes: ~1e-6 expected |" % (E0_CLUSTER, fmt(m, 3), at))
        if dev_lin:
            m, at = max(dev_lin)
            rms = math.sqrt(sum(v * v for v, _ in dev_lin) / len(dev_lin))
            w("| e* (this run) vs Eq. 3.3 with d = 2 eps_a | %s (RMS %s) | %.3f | the paper's first-order "
              "model (black dashed line of Fig. 11): how well d = 2 eps_a describes this run |"
              % (fmt(m, 3), fmt(rms, 3), at))
        w("")
        res["dev_e"] = dev_e[0]
        if dev_e[0] > 1e-9 * max(1.0, abs(e0)):
            notes.append("e departs from (1 + e0) exp(-eps_a) - 1 by %.3g (more than round-off)" % dev_e[0])
        if dev_sx and max(dev_sx)[0] > 1e-9:
            notes.append("e* departs from Eq. 3.3 with the simulated d and the sample's E0 by %.3g "
                         "(more than round-off)" % max(dev_sx)[0])
        if dev_sd and max(dev_sd)[0] > 1e-4:
            notes.append("e* departs from Eq. 3.3 with the simulated d and E0 = %.5f by %.3g"
                         % (E0_CLUSTER, max(dev_sd)[0]))
    else:
        w("No void_ratio column in the oedometer history.")
        w("")
        notes.append("no void_ratio in the oedometer history")

    # ---- stress-strain
    w("## 4. Stress-strain (Fig. 7)")
    w("")
    ap = pairs(eps, sa)
    bpp = pairs(eps, sb)
    if ap:
        mpa = lambda col_: [v / 1e6 if v is not None else None for v in col_]
        series = [dict(x=eps, y=mpa(sa), label="axial stress (top plate)", color=COLORS[2], width=2.0)]
        if sb:
            series.append(dict(x=eps, y=mpa(sb), label="bottom stress", color=COLORS[1], dash="6 3"))
        svg_figure(os.path.join(out, "fig_stress_strain.svg"),
                   [dict(series=series, xlabel="axial strain eps_a = ln(h0/h)",
                         ylabel="stress (MPa)", legend="top-left",
                         title="Oedometric stress against axial strain (paper Fig. 7)")])
        w("![stress-strain](fig_stress_strain.svg)")
        w("")
        w("| eps_a | 0.1 | 0.2 | 0.3 | 0.4 | 0.5 | 0.55 | 0.6 |")
        w("|---|---|---|---|---|---|---|---|")
        for label, pts in (("axial stress (MPa)", ap), ("bottom stress (MPa)", bpp)):
            if pts:
                vals = [interp_at(pts, x) for x in (0.1, 0.2, 0.3, 0.4, 0.5, 0.55, 0.6)]
                w("| %s | %s |" % (label, " | ".join(fmt(v / 1e6, 3) if v is not None else "–" for v in vals)))
        w("")
        end_x, end_s = ap[-1]
        s60 = interp_at(ap, 0.6)
        smax = max(p[1] for p in ap)
        txt = ("End of the run: eps_a = %.3f, axial stress %s MPa (maximum %s MPa); summary "
               "`final_stress` %s MPa." % (end_x, fmt(end_s / 1e6, 4), fmt(smax / 1e6, 4),
                                           fmt(_f(os_.get("final_stress")) / 1e6 if _f(os_.get("final_stress")) is not None else None, 4)))
        if s60 is not None:
            txt += (" At eps_a = 60 %%: %s MPa, against 18.17 MPa quoted for the 35 x 12.2 cm "
                    "sample (Fig. 6b; ratio %s). The paper finds the curves of all six sizes "
                    "alike (Fig. 7), so this is the nearest thing to an end value for sample 6, "
                    "read from the text, not from a curve." % (fmt(s60 / 1e6, 4), fmt(s60 / 1e6 / PAPER_FINAL_STRESS_MPA, 3)))
        w(txt)
        w("")
        s40, s50 = interp_at(ap, 0.4), interp_at(ap, 0.5)
        if s40 and s50 and s60:
            w("Shape: the paper describes a slowly rising stress while clusters break, then a rapid rise "
              "once all bonds are broken (eps_a >= 50 %%). Here the stress grows by a factor %.2f from "
              "40 %% to 50 %% and %.2f from 50 %% to 60 %%." % (s50 / s40, s60 / s50))
            w("")
        ev = pairs(eps, e)
        if ev and s60 is not None:
            # Equal density: the strain is measured from each sample's own h0, and
            # a looser start (a larger e0) reaches a given e later. The paper's
            # sample at eps_a follows e = (1 + e0_paper) exp(-eps_a) - 1 (Eq. 3.3's
            # first part), with e0_paper from Table 1.
            e0p = paper_row[6]
            e_end = ev[-1][1]
            x0, y0 = ev[0]
            e0r = (1 + y0) * math.exp(x0) - 1
            e_p60 = (1 + e0p) * math.exp(-0.6) - 1
            w("At equal density: this run starts at e0 = %.3f, Table 1's sample %d at %.3f, so the "
              "same strain finds the two samples at different densities. This run ends (eps_a = %.3f) "
              "at e = %.3f, which the paper's sample reaches at eps_a = %.3f; the paper's sample is at "
              "e = %.3f at 60 %%, which this run would reach at eps_a = %.3f. The paper's rapid rise "
              "(\"once all the initial bonds are broken, eps_a >= 50 %%\") and its 18.17 MPa are "
              "therefore beyond the density this run reached: compare the end stress only once a run "
              "has been taken to e = %.3f (`oedometer.max_strain` %.2f)."
              % (e0r, paper_row[0], e0p, ev[-1][0], e_end, math.log((1 + e0p) / (1 + e_end)),
                 e_p60, math.log((1 + e0r) / (1 + e_p60)), e_p60,
                 math.ceil(100 * math.log((1 + e0r) / (1 + e_p60))) / 100))
            w("")
        if bpp:
            ratios = [sbv / sav for (x, sav), (_, sbv) in zip(ap, bpp)
                      if sav and abs(sav) > 0 and x >= 0.05]
            r = median(ratios)
            if r is not None:
                w("Bottom over top stress, median for eps_a >= 5 %%: %.3f (below 1: friction on the mould wall "
                  "carries part of the load)." % r)
                w("")
        if s60 is None:
            notes.append("the oedometer did not reach eps_a = 60 %% (end %.3f)" % end_x)
    else:
        w("No axial_stress column in the oedometer history.")
        w("")

    # ---- inertial number
    ip = pairs(eps, inr)
    if ip:
        pos = [p for p in ip if p[1] > 0]
        # an independent estimate: I = (d eps/dt) a sqrt(rho / sigma_a)
        chk = []
        tp = [(x, ti, s) for x, ti, s in zip(eps, tt or [None] * len(eps), sa or [None] * len(eps))
              if x is not None and ti is not None and s is not None]
        for (x0, t0, _), (x1, t1, s1) in zip(tp, tp[1:]):
            if t1 > t0 and s1 > 0:
                chk.append((x1, (x1 - x0) / (t1 - t0) * GRAIN_SIZE * math.sqrt(DENSITY / s1)))
        series = [dict(x=[p[0] for p in ip], y=[p[1] for p in ip], label="inertial number (history)",
                       color=COLORS[4], width=2.0)]
        if chk:
            series.append(dict(x=[p[0] for p in chk], y=[p[1] for p in chk],
                               label="(d eps/dt) a sqrt(rho/sigma_a), from the history", color=COLORS[5],
                               dash="3 3", width=1.2))
        svg_figure(os.path.join(out, "fig_inertial_number.svg"),
                   [dict(series=series, xlabel="axial strain eps_a = ln(h0/h)", ylabel="I", logy=True,
                         hlines=[(PAPER_INERTIAL, "paper: I ~ 1e-4", "#000", "6 4"),
                                 (QUASI_STATIC_I, "quasi-static limit 1e-3", "#b2182b", "2 3")],
                         title="Inertial number during the oedometer")])
        mid = [p[1] for p in pos if FIT_WINDOW[0] <= p[0] <= FIT_WINDOW[1]]
        txt = ("![inertial number](fig_inertial_number.svg)\n\nInertial number during the oedometer "
               "(history column): %s to %s over the run (median %s)" %
               (fmt(min(p[1] for p in pos), 3) if pos else "–",
                fmt(max(p[1] for p in pos), 3) if pos else "–",
                fmt(median([p[1] for p in pos]), 3)))
        if mid:
            txt += ", %s to %s for eps_a in [15 %%, 40 %%]" % (fmt(min(mid), 3), fmt(max(mid), 3))
        above = [p[0] for p in pos if p[1] > QUASI_STATIC_I]
        txt += ". The paper: of the order of 1e-4, quasi-static below 1e-3; "
        if above:
            txt += ("%d of %d rows are above 1e-3, between eps_a = %.3f and %.3f (a small stress at the"
                    " start of loading gives a large I)." % (len(above), len(pos), min(above), max(above)))
        else:
            txt += "no row is above 1e-3."
        if chk:
            ratio = median([c[1] / v for c, v in zip(chk, [interp_at(ip, c[0]) for c in chk]) if v])
            txt += (" Recomputed from the strain rate and sigma_a with a = 0.02 m, rho = 2000 kg/m^3: median "
                    "ratio to the column %s (not 1 if the engine takes another pressure)." % fmt(ratio, 3))
        res["inertial"] = txt
    return res


if __name__ == "__main__":
    sys.exit(main(sys.argv))

#!/usr/bin/python3
"""Fig. 5 of the paper from a campaign: the number density n of the deposited samples
against the deposition friction, one point per friction value at the mean of its
succeeded members, with error bars of +- one sample standard deviation (n - 1), the
experimental n = 157 840 /m^3 of the paper (section 3.1) as a dashed line.

  bench/campaigns/fig5.py --server URL --campaign ID [-o fig5.svg]
  bench/campaigns/fig5.py --stats stats.json [-o fig5.svg]     (a saved GET /campaigns/ID/stats)

Options: --parameter (the varied pointer, /deposition/friction), --field
(number_density), --token (or $TUBE_TOKEN), --markdown FILE (the table of every
parameter point: n, e, e*, h0, simulated and wall time per run, mean +- sd, beside
Table 1's sample 6; --stats-out FILE saves the stats answer it was made from). Prints the table it plots. Python 3
standard library only (the client package of client/python, found beside this tree)."""

import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "client", "python", "src"))

N_EXPERIMENT = 157840.0  # clusters per m^3 (paper, section 3.1: reached at mu ~ 0.08)
# Table 1, sample 6 (203 shells, 11 x 13.5 cm): n (1/m^3), e, e*, h0 (m).
TABLE1_SAMPLE6 = {"number_density": 158800.0, "void_ratio": 2.538, "void_ratio_star": 0.632, "packing_height": 0.135}


def mean_sd(fields, name, scale=1.0, digits=4):
    """'mean ± sd (n=k)' of one summary field of a stats group, scaled."""
    s = fields.get(name)
    if not s or not s.get("count"):
        return "–"
    m = s["mean"] * scale
    if s["count"] < 2 or s.get("std") is None:
        return f"{m:.{digits}g} (n=1)"
    return f"{m:.{digits}g} ± {s['std'] * scale:.2g} (n={s['count']})"


def unsettled(table, parameter):
    """(point, seed) of the succeeded members whose deposition stopped at its
    max_time without coming to rest (summary at_rest: false), from a GET
    /campaigns/ID/table answer: their n is the plate's last position."""
    cols = table["columns"]
    at = {c: i for i, c in enumerate(cols)}
    if "at_rest" not in at or parameter not in at:
        return []
    return sorted((r[at[parameter]], r[at["seed"]]) for r in table["rows"]
                  if r[at["state"]] == "succeeded" and r[at["at_rest"]] is False)


def markdown(stats, parameter, not_at_rest=None):
    """The table of every parameter point of the first stage, beside Table 1."""
    rows = []
    for g in stats["groups"]:
        if g["stage"] != "base":
            continue
        f = g["fields"]
        n = f.get("number_density") or {}
        dev = (f"{100 * (n['mean'] / TABLE1_SAMPLE6['number_density'] - 1):+.2f} %" if n.get("count") else "–")
        rows.append((g["point"][parameter],
                     f"| {g['point'][parameter]:g} | {g['succeeded']} | {g['failed']} | "
                     f"{mean_sd(f, 'number_density', digits=6)} | {dev} | {mean_sd(f, 'void_ratio')} | "
                     f"{mean_sd(f, 'void_ratio_star')} | {mean_sd(f, 'initial_height', 100)} | "
                     f"{mean_sd(f, 'time', digits=3)} | {mean_sd(f, 'wall_time_s', 1 / 60, 3)} |"))
    head = ("| deposition friction | succeeded | failed | n (1/m^3) | against Table 1 | e | e* | h0 (cm) "
            "| simulated time (s) | wall time per run (min) |\n|---|---|---|---|---|---|---|---|---|---|\n")
    foot = ("\nTable 1, sample 6: n = 158,800 /m^3, e = 2.538, e* = 0.632, h0 = 13.5 cm. Means over the "
            "succeeded members; ± is the sample standard deviation (n - 1). h0 is the seating plate's "
            "height at the seating stress (the `deposition` summary's `initial_height`).\n")
    if not_at_rest is None:
        foot += ("\n(Made from saved stats: whether every member came to rest is in the campaign's "
                 "table, not read here.)\n")
    elif not_at_rest:
        foot += ("\nStopped at max_time without coming to rest (at_rest: false; counted above, their n is "
                 "the plate's last position): " + ", ".join(f"{x:g} seed {seed}" for x, seed in not_at_rest)
                 + ".\n")
    else:
        foot += "\nEvery succeeded member came to rest (at_rest: true in the campaign's table).\n"
    return head + "\n".join(r for _, r in sorted(rows, key=lambda r: r[0])) + "\n" + foot


def points_of(stats, parameter, field):
    """(x, count, mean, std, failed) per parameter point of the first stage, x sorted."""
    if parameter not in stats.get("parameters", []):
        raise SystemExit(f"fig5: the campaign does not vary {parameter} (it varies {stats.get('parameters')})")
    out = []
    for g in stats["groups"]:
        if g["stage"] != "base":
            continue
        s = g["fields"].get(field) or {"count": 0, "mean": None, "std": None}
        out.append((g["point"][parameter], s["count"], s["mean"], s["std"], g["failed"]))
    return sorted(out, key=lambda p: p[0])


def nice_ticks(lo, hi, n=5):
    if hi <= lo:
        hi = lo + 1
    step = 10 ** math.floor(math.log10((hi - lo) / n))
    for m in (1, 2, 2.5, 5, 10):
        if (hi - lo) / (m * step) <= n:
            step *= m
            break
    first = math.floor(lo / step) * step
    ticks = []
    t = first
    while t <= hi + step * 1e-9:
        ticks.append(round(t, 12))
        t += step
    return ticks


def svg(points, parameter, field, title):
    w, h, left, right, top, bottom = 640, 420, 80, 20, 40, 60
    xs = [p[0] for p in points]
    ys = [v for p in points if p[2] is not None for v in (p[2] - (p[3] or 0), p[2] + (p[3] or 0))]
    ys.append(N_EXPERIMENT)
    x0, x1 = min(xs), max(xs)
    pad = (x1 - x0) * 0.08 or 0.01
    x0, x1 = x0 - pad, x1 + pad
    y0, y1 = min(ys), max(ys)
    ypad = (y1 - y0) * 0.1 or abs(y1) * 0.05 or 1
    y0, y1 = y0 - ypad, y1 + ypad

    def X(x):
        return left + (x - x0) / (x1 - x0) * (w - left - right)

    def Y(y):
        return top + (y1 - y) / (y1 - y0) * (h - top - bottom)

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect x="0" y="0" width="{w}" height="{h}" fill="white"/>',
           f'<text x="{w / 2}" y="20" text-anchor="middle" font-size="14">{title}</text>',
           f'<rect x="{left}" y="{top}" width="{w - left - right}" height="{h - top - bottom}" fill="none" stroke="#333"/>']
    for t in nice_ticks(x0, x1):
        if x0 <= t <= x1:
            out.append(f'<line x1="{X(t):.2f}" y1="{h - bottom}" x2="{X(t):.2f}" y2="{h - bottom + 5}" stroke="#333"/>'
                       f'<text x="{X(t):.2f}" y="{h - bottom + 18}" text-anchor="middle">{t:g}</text>')
    for t in nice_ticks(y0, y1):
        if y0 <= t <= y1:
            out.append(f'<line x1="{left - 5}" y1="{Y(t):.2f}" x2="{left}" y2="{Y(t):.2f}" stroke="#333"/>'
                       f'<line x1="{left}" y1="{Y(t):.2f}" x2="{w - right}" y2="{Y(t):.2f}" stroke="#eee"/>'
                       f'<text x="{left - 8}" y="{Y(t) + 4:.2f}" text-anchor="end">{t:g}</text>')
    out.append(f'<text x="{(left + w - right) / 2}" y="{h - 15}" text-anchor="middle">deposition friction '
               f'{parameter} (-)</text>')
    out.append(f'<text x="18" y="{(top + h - bottom) / 2}" text-anchor="middle" '
               f'transform="rotate(-90 18 {(top + h - bottom) / 2})">{field} (1/m^3)</text>')
    out.append(f'<line class="experiment" x1="{left}" y1="{Y(N_EXPERIMENT):.2f}" x2="{w - right}" '
               f'y2="{Y(N_EXPERIMENT):.2f}" stroke="#777" stroke-dasharray="6 4"/>'
               f'<text x="{w - right - 4}" y="{Y(N_EXPERIMENT) - 5:.2f}" text-anchor="end" fill="#555">'
               f'experiment (paper): n = 157 840 /m^3</text>')
    line = [f"{X(p[0]):.2f},{Y(p[2]):.2f}" for p in points if p[2] is not None]
    if len(line) > 1:
        out.append(f'<polyline points="{" ".join(line)}" fill="none" stroke="#1f77b4" stroke-width="1.5"/>')
    for x, count, mean, sd, failed in points:
        if mean is None:
            continue
        if sd is not None:
            out.append(f'<g class="errorbar" data-x="{x}" data-low="{mean - sd}" data-high="{mean + sd}" stroke="#1f77b4">'
                       f'<line x1="{X(x):.2f}" y1="{Y(mean - sd):.2f}" x2="{X(x):.2f}" y2="{Y(mean + sd):.2f}"/>'
                       f'<line x1="{X(x) - 5:.2f}" y1="{Y(mean - sd):.2f}" x2="{X(x) + 5:.2f}" y2="{Y(mean - sd):.2f}"/>'
                       f'<line x1="{X(x) - 5:.2f}" y1="{Y(mean + sd):.2f}" x2="{X(x) + 5:.2f}" y2="{Y(mean + sd):.2f}"/>'
                       f'</g>')
        out.append(f'<circle class="mean" data-x="{x}" data-mean="{mean}" data-count="{count}" cx="{X(x):.2f}" '
                   f'cy="{Y(mean):.2f}" r="4" fill="#1f77b4"><title>{parameter} = {x}: n = {mean:.6g} +- '
                   f'{(sd if sd is not None else float("nan")):.3g} ({count} runs{f", {failed} failed" if failed else ""})'
                   f'</title></circle>')
    out.append(f'<text x="{left + 6}" y="{top + 16}" fill="#555">points: mean of the succeeded runs; bars: +- 1 sample '
               f'standard deviation</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--server", default=os.environ.get("TUBE_SERVER", "http://127.0.0.1:8080"))
    ap.add_argument("--token", default=None)
    ap.add_argument("--campaign", help="the campaign's id")
    ap.add_argument("--stats", help="a saved GET /campaigns/ID/stats answer instead of --campaign")
    ap.add_argument("--parameter", default="/deposition/friction")
    ap.add_argument("--field", default="number_density")
    ap.add_argument("-o", "--output", default="fig5.svg")
    ap.add_argument("--markdown", help="also write the table of every parameter point here")
    ap.add_argument("--stats-out", help="save the stats answer the figure was made from here")
    a = ap.parse_args(argv)
    not_at_rest = None
    if a.stats:
        with open(a.stats, encoding="utf-8") as f:
            stats = json.load(f)
    elif a.campaign:
        import tubedem  # noqa: PLC0415

        client = tubedem.Client(a.server, a.token)
        stats = client.get(f"/campaigns/{a.campaign}/stats")
        not_at_rest = unsettled(client.get(f"/campaigns/{a.campaign}/table"), a.parameter)
    else:
        ap.error("give --campaign ID (with --server) or --stats FILE")
    points = points_of(stats, a.parameter, a.field)
    title = f"n against deposition friction (campaign {stats.get('campaign', '')[:8]})"
    # Every file is written before anything is said about it: a reader that
    # stops reading (`| head`) must not cut the writing short.
    outputs = [(a.stats_out, lambda: json.dumps(stats, indent=1) + "\n"),
               (a.output, lambda: svg(points, a.parameter, a.field, title)),
               (a.markdown, lambda: markdown(stats, a.parameter, not_at_rest))]
    written = []
    for path, text in outputs:
        if path:
            with open(path + ".tmp", "w", encoding="utf-8") as f:
                f.write(text())
            os.replace(path + ".tmp", path)
            written.append(path)
    print(f"{'friction':>10} {'runs':>5} {'failed':>6} {'mean n (1/m^3)':>16} {'sd':>10}")
    for x, count, mean, sd, failed in points:
        print(f"{x:>10g} {count:>5} {failed:>6} {mean if mean is not None else float('nan'):>16.6g} "
              f"{sd if sd is not None else float('nan'):>10.4g}")
    for path in written:
        print(f"wrote {path}")


if __name__ == "__main__":
    main()

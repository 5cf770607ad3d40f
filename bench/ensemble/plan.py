#!/usr/bin/env python3
"""Writes the job lists of the paper-reproduction ensemble (issue 15) for run.py.

  plan.py calibration [--frictions 0,0.04,0.08,0.15,0.3] [--seeds 1,2,3]
      depositions of sample 6 (Table 1 preset 6) at each deposition friction and
      seed: Fig. 5 (n against friction) made anew on the sample-6 mould.
  plan.py ensemble --friction MU [--seeds 11,12,13] [--max-strain 0.68]
                   [--plate-velocity 0.05]
      depositions of sample 6 at MU, each followed by its oedometer at the
      paper's plate speed to max_strain (far enough that e reaches 0.94, the
      paper's e at eps_a = 0.6).

Prints the JSON list on stdout. Names: dep-mu<MU>-s<SEED>, oed-mu<MU>-s<SEED>.
"""
import argparse
import json
import sys


def floats(text):
    return [float(x) for x in text.split(",") if x.strip()]


def ints(text):
    return [int(x) for x in text.split(",") if x.strip()]


def deposition(mu, seed):
    return {"name": "dep-mu%g-s%d" % (mu, seed),
            "spec": {"kind": "deposition", "name": "sample 6, friction %g, seed %d" % (mu, seed),
                     "seed": seed, "deposition": {"preset": 6, "friction": mu}}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    c = sub.add_parser("calibration")
    c.add_argument("--frictions", type=floats, default=[0, 0.04, 0.08, 0.15, 0.3])
    c.add_argument("--seeds", type=ints, default=[1, 2, 3])
    e = sub.add_parser("ensemble")
    e.add_argument("--friction", type=float, required=True)
    e.add_argument("--seeds", type=ints, default=[11, 12, 13])
    e.add_argument("--max-strain", type=float, default=0.68)
    e.add_argument("--plate-velocity", type=float, default=0.05)
    a = ap.parse_args()
    jobs = []
    if a.what == "calibration":
        # Seed-major: every friction gets its first seed before any gets a second.
        for seed in a.seeds:
            for mu in a.frictions:
                jobs.append(deposition(mu, seed))
    else:
        for seed in a.seeds:
            jobs.append(deposition(a.friction, seed))
        for seed in a.seeds:
            dep = deposition(a.friction, seed)
            jobs.append({"name": "oed-mu%g-s%d" % (a.friction, seed),
                         "spec": {"kind": "oedometer",
                                  "name": "sample 6, friction %g, seed %d, oedometer" % (a.friction, seed),
                                  "seed": seed,
                                  "oedometer": {"sample": {"job": dep["name"]},
                                                "plate_velocity": a.plate_velocity,
                                                "max_strain": a.max_strain}}})
    json.dump(jobs, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()

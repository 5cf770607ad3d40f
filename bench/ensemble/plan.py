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

  plan.py screen --sample RESULT_H5 [--plate-velocity 0.5] [--max-strain 0.68]
      one oedometer per candidate cause of the stress gap (docs/validation/
      ensemble/screening.md), all from one deposited sample: the paper's
      parameters (base), kn = kt x 1.3 (kn13: the paper's code counts ~1.3x the
      contacts of ours at overlaps of 0.3 r), wall friction 0.02 (wf002), normal
      damping 0.34 (damp034: the paper's code's example restitution 0.1). Ten
      times the paper's plate speed (a tenth of the steps): on the same sample
      base's stress at e = 0.94 is 4 % below the 0.05 m/s run's, at e = 0.879
      54 % above (one run each: rate and chaos not separated), so compare the
      variants with each other, not with the paper. Compare with screen.py.
      Four more, asked for with --variants: friction 0.45 between the bodies
      (mu045: how much the stress of the crushed packing depends on friction)
      and Cundall damping 0.3 (cundall03: the paper uses a numerical damping of
      the resultants "like in [17]" without its value; ours is 0.1), and
      Rockable's bond (rockbond: a mode-II bond dashpot and Eq. 2.2 on the
      total bond force, bond.tangential_damping and bond.yield_on_total_force),
      and rockall: damp034, cundall03 and rockbond at once.
      --variants base,kn13,... picks variants by name (default: the first four).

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
    sc = sub.add_parser("screen")
    sc.add_argument("--sample", required=True)
    sc.add_argument("--max-strain", type=float, default=0.68)
    sc.add_argument("--plate-velocity", type=float, default=0.5)
    sc.add_argument("--variants", default="base,kn13,wf002,damp034")
    a = ap.parse_args()
    jobs = []
    if a.what == "calibration":
        # Seed-major: every friction gets its first seed before any gets a second.
        for seed in a.seeds:
            for mu in a.frictions:
                jobs.append(deposition(mu, seed))
    elif a.what == "screen":
        # Each variant: name, description, and the spec groups it changes
        # (contact, time, oedometer, bond), merged into the baseline's.
        rock_bond = {"tangential_damping": True, "yield_on_total_force": True}
        variants = [("base", "baseline (paper parameters)", {}),
                    ("kn13", "kn = kt = 7.15e6 (x1.3, Rockable's contact multiplicity)",
                     {"contact": {"kn": 7.15e6, "kt": 7.15e6}}),
                    ("wf002", "wall friction 0.02", {"contact": {"wall_friction": 0.02}}),
                    ("damp034", "normal damping 0.34 (Rockable example's restitution 0.1)",
                     {"contact": {"normal_damping": 0.34}}),
                    # The compression's friction is oedometer.friction (contact.friction
                    # would change nothing there, and the engine refuses it).
                    ("mu045", "friction 0.45 between the bodies (paper: 0.30)",
                     {"oedometer": {"friction": 0.45}}),
                    ("cundall03", "Cundall numerical damping 0.3 (ours: 0.1)",
                     {"time": {"numerical_damping": 0.3}}),
                    # Rockable's bond: dashpots in both directions, Eq. 2.2 on the total force.
                    ("rockbond", "bond dashpot in mode II too and Eq. 2.2 on the total bond force "
                     "(Rockable's bond)", {"bond": rock_bond}),
                    # Everything the paper leaves open set as its code's example or form:
                    # damp034, cundall03 and rockbond at once, friction 0.30 as the paper.
                    ("rockall", "damp034 + cundall03 + rockbond at once (the paper's code's "
                     "damping and bond form, friction 0.30)",
                     {"contact": {"normal_damping": 0.34}, "time": {"numerical_damping": 0.3},
                      "bond": rock_bond})]
        known = [v[0] for v in variants]
        wanted = [w for w in a.variants.split(",") if w]
        for w in wanted:
            if w not in known:
                ap.error("unknown variant %r (known: %s)" % (w, ", ".join(known)))
        for name, what, changes in variants:
            if name not in wanted:
                continue
            spec = {"kind": "oedometer", "seed": 1,
                    "name": "screen at %g m/s: %s" % (a.plate_velocity, what),
                    "contact": {"max_overlap": 1.6},
                    "oedometer": {"sample": {"file": a.sample},
                                  "plate_velocity": a.plate_velocity,
                                  "max_strain": a.max_strain}}
            for group, values in changes.items():
                spec[group] = dict(spec.get(group, {}), **values)
            jobs.append({"name": name, "spec": spec})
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

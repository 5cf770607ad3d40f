"""bench/ensemble/archive.py: the thinned copy of a finished member, read back by the report.

Synthetic members (an oedometer whose stress and broken fraction are known
functions of the strain, a deposition with a fall and a seating) written in the
layout of bench/ensemble/run.py; no engine needed.
"""

import importlib.util
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
ARCHIVE = os.path.join(ROOT, "bench", "ensemble", "archive.py")


def load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


report = load("ensemble_report", os.path.join(ROOT, "bench", "ensemble", "report.py"))

E0_SAMPLE = 2.5


def write_member(d, name, kind, rows, summary, events=0):
    with open(os.path.join(d, name + ".ndjson"), "w", encoding="utf-8") as f:
        for i, r in enumerate(rows):
            f.write(json.dumps(dict(type="history", **r)) + "\n")
            f.write(json.dumps({"type": "progress", "fraction": i / len(rows)}) + "\n")
        for k in range(events):
            f.write(json.dumps({"type": "event", "event": "bond_break", "step": k,
                                "fI_ratio": 0.5, "fII_ratio": 0.5}) + "\n")
        if summary is not None:
            f.write(json.dumps(dict(type="summary", kind=kind, **summary)) + "\n")
    with open(os.path.join(d, name + ".spec.json"), "w", encoding="utf-8") as f:
        json.dump({"kind": kind, "seed": 1, "deposition": {"friction": 0.02}}, f)
    with open(os.path.join(d, name + ".log"), "w", encoding="utf-8") as f:
        f.write(f"tube-dem 0.1.0 (git 0123abc): {kind}\n")


def oedometer_rows(n=6800, eps_max=0.68):
    rows = []
    for i in range(n + 1):
        eps = eps_max * i / n
        rows.append({
            "step": 100 * i, "time": eps / 0.4, "axial_strain": eps,
            "axial_stress": 1e5 * math.exp(6 * eps) * (1 + 0.05 * math.sin(900 * eps)),
            "bottom_stress": 0.9e5 * math.exp(6 * eps), "sample_height": 0.13 * math.exp(-eps),
            "contacts": 800.0 + i, "clusters_broken_fraction": min(1.0, 2 * eps),
            "bonds_broken_fraction": min(1.0, eps), "fragments": 203.0,
            "void_ratio": (1 + E0_SAMPLE) * math.exp(-eps) - 1,
            "void_ratio_star": 0.6 * math.exp(-eps), "inertial_number": 1e-4 * (1 + (i % 7)),
            "kinetic_energy": 1e-3, "void_ratio_star_eq33": 0.6,
        })
    return rows


class ArchiveTest(unittest.TestCase):
    def run_archive(self, *args):
        return subprocess.run([sys.executable, ARCHIVE, *args], capture_output=True, text=True)

    def test_oedometer_is_thinned_by_strain_and_reads_back_to_the_same_numbers(self):
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "run"), os.path.join(d, "kept")
            os.makedirs(src)
            write_member(src, "oed-a", "oedometer", oedometer_rows(),
                         {"e0": E0_SAMPLE, "E0": 1.17, "steps": 680000, "wall_time_s": 5000.0},
                         events=500)
            r = self.run_archive(src, dst, "oed-a", "--check")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("341 of 6801 history rows", r.stdout)
            with open(os.path.join(dst, "oed-a.ndjson"), encoding="utf-8") as f:
                records = [json.loads(line) for line in f]
            types = [x["type"] for x in records]
            self.assertNotIn("progress", types)
            self.assertNotIn("event", types)
            self.assertEqual(types.count("summary"), 1)
            hist = [x for x in records if x["type"] == "history"]
            self.assertEqual(hist[0]["axial_strain"], 0.0)
            self.assertAlmostEqual(hist[-1]["axial_strain"], 0.68, places=12)
            self.assertNotIn("void_ratio_star_eq33", hist[1])
            steps = [b["axial_strain"] - a["axial_strain"] for a, b in zip(hist, hist[1:])]
            self.assertGreaterEqual(min(steps), 0.002 - 1e-12)
            self.assertLess(max(steps), 0.0021)
            full = report.oedometer_row(report.read_job(src, "oed-a"), {})
            kept = report.oedometer_row(report.read_job(dst, "oed-a"), {})
            self.assertFalse(kept["running"])
            for key in ("stress_0.3", "stress_0.5", "stress_0.6", "stress_e094", "eps_e094",
                        "rate", "d_50", "eps_max"):
                self.assertAlmostEqual(kept[key] / full[key], 1.0, delta=1e-2, msg=key)
            self.assertAlmostEqual(kept["rate"], 2.0, delta=1e-6)
            # the spec and the log (whose first line names the engine) come whole
            self.assertEqual(report.engine_of(report.read_job(dst, "oed-a")), "0123abc")

    def test_keep_events_keeps_the_bond_breaks(self):
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "run"), os.path.join(d, "kept")
            os.makedirs(src)
            write_member(src, "oed-a", "oedometer", oedometer_rows(680), {"e0": E0_SAMPLE}, events=7)
            r = self.run_archive(src, dst, "oed-a", "--keep-events")
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(os.path.join(dst, "oed-a.ndjson"), encoding="utf-8") as f:
                self.assertEqual(sum('"event"' in line for line in f), 7)

    def test_deposition_keeps_the_top_of_the_fall_and_the_summary(self):
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "run"), os.path.join(d, "kept")
            os.makedirs(src)
            rows = []
            for i in range(1500):
                t = i * 1e-3
                seated = t >= 0.7777
                rows.append({"step": i, "time": t, "contacts": 10.0 * i,
                             "packing_height": 0.5 - 0.5 * t if t < 0.7 else 0.14 + 1e-6 * i,
                             "plate_height": 0.135 if seated else None,
                             "plate_stress": 1000.0 if seated else 0.0,
                             "number_density": 1.5e5, "void_ratio": 2.5, "void_ratio_star": 0.6})
            write_member(src, "dep-a", "deposition", rows,
                         {"number_density": 158000.0, "shells": 203, "mould_diameter": 0.11,
                          "initial_height": 0.135, "void_ratio": 2.5})
            r = self.run_archive(src, dst, "dep-a")
            self.assertEqual(r.returncode, 0, r.stderr)
            full = report.deposition_row(report.read_job(src, "dep-a"))
            kept = report.deposition_row(report.read_job(dst, "dep-a"))
            self.assertEqual(kept["n"], 158000.0)
            self.assertAlmostEqual(kept["top"], full["top"], delta=1e-12)
            self.assertAlmostEqual(kept["top"], 0.14 + 1e-6 * 777, delta=1e-12)

    def test_a_failed_member_is_kept_with_its_error_and_its_marker(self):
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "run"), os.path.join(d, "kept")
            os.makedirs(src)
            write_member(src, "oed-f", "oedometer", oedometer_rows(6520, 0.652), None)
            with open(os.path.join(src, "oed-f.ndjson"), "a", encoding="utf-8") as f:
                f.write(json.dumps({"type": "error", "message": "overlap deeper than 1 x r"}) + "\n")
            open(os.path.join(src, "oed-f.failed"), "w").close()
            r = self.run_archive(src, dst, "oed-f")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertTrue(os.path.exists(os.path.join(dst, "oed-f.failed")))
            kept = report.oedometer_row(report.read_job(dst, "oed-f"), {})
            self.assertTrue(kept["failed"])
            self.assertAlmostEqual(kept["eps_max"], 0.652, places=9)
            self.assertIsNotNone(kept["stress_0.6"])

    def test_a_running_member_and_a_missing_one_are_refused_by_name(self):
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "run"), os.path.join(d, "kept")
            os.makedirs(src)
            write_member(src, "oed-r", "oedometer", oedometer_rows(100), None)
            r = self.run_archive(src, dst, "oed-r")
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("oed-r.ndjson: no summary record", r.stderr)
            self.assertFalse(os.path.exists(os.path.join(dst, "oed-r.ndjson")))
            r = self.run_archive(src, dst, "oed-none")
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("oed-none.ndjson: no such member", r.stderr)
            r = self.run_archive(src, src, "oed-r")
            self.assertEqual(r.returncode, 2)
            self.assertIn("DEST_DIR must not be RUN_DIR", r.stderr)


class StressCrossingTest(unittest.TestCase):
    """e at equal stress: where the averaged stress 1e5 exp(6 eps) first reaches
    sigma, eps = ln(sigma / 1e5) / 6, and e = 3.5 exp(-eps) - 1 there."""

    def curves(self):
        rows = oedometer_rows()
        stress = [(r["axial_strain"], r["axial_stress"]) for r in rows]
        e = [(r["axial_strain"], r["void_ratio"]) for r in rows]
        return stress, e

    def test_the_crossing_is_where_the_averaged_stress_reaches_sigma(self):
        stress, e = self.curves()
        for sigma in (1e6, 3e6, 5e6):
            eps, ev = report.stress_crossing(stress, e, sigma)
            want = math.log(sigma / 1e5) / 6
            # the +-0.01 window leaves 0.5 % of the 5 % ripple: ~1e-3 in eps
            self.assertAlmostEqual(eps, want, delta=2e-3, msg=sigma)
            self.assertAlmostEqual(ev, (1 + E0_SAMPLE) * math.exp(-eps) - 1, delta=1e-6, msg=sigma)

    def test_a_stress_not_reached_or_only_in_the_last_window_gives_none(self):
        stress, e = self.curves()
        self.assertEqual(report.stress_crossing(stress, e, 1e7), (None, None))  # eps 0.77 > 0.68
        # 5.65 MPa is reached at eps 0.672: only within the last 0.01
        self.assertEqual(report.stress_crossing(stress, e, 5.65e6), (None, None))
        self.assertEqual(report.stress_crossing([], e, 1e6), (None, None))


class VariantTest(unittest.TestCase):
    """A run that changes the paper's protocol is a variant, kept apart from the ensemble."""

    def test_what_a_spec_changes_is_named_and_the_paper_s_protocol_is_none(self):
        paper = {"kind": "oedometer", "oedometer": {"plate_velocity": 0.05, "friction": 0.3, "max_strain": 0.68,
                                                    "sample": {"file": "x.h5"}},
                 "contact": {"max_overlap": 1.6}}
        self.assertIsNone(report.variant_of(paper))
        self.assertIsNone(report.variant_of({"kind": "oedometer"}))
        f045 = json.loads(json.dumps(paper))
        f045["oedometer"]["friction"] = 0.45
        self.assertEqual(report.variant_of(f045), "oedometer.friction 0.45")
        fast = json.loads(json.dumps(paper))
        fast["oedometer"]["plate_velocity"] = 0.5
        fast["time"] = {"numerical_damping": 0.3}
        fast["contact"]["normal_damping"] = 0.34
        self.assertEqual(report.variant_of(fast), "oedometer.plate_velocity 0.5, contact.normal_damping 0.34, "
                                                  "time.numerical_damping 0.3")

    def test_a_name_in_two_run_dirs_is_read_from_the_first(self):
        with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
            write_member(a, "oed-x", "oedometer", oedometer_rows(n=50), None)
            write_member(b, "oed-x", "oedometer", oedometer_rows(n=80), None)
            got = report.jobs([a, b])
            self.assertEqual([j["name"] for j in got], ["oed-x"])
            self.assertEqual(got[0]["dir"], a)


class RecordedMembersTest(unittest.TestCase):
    def test_a_recorded_member_counts_in_the_tables_and_not_in_the_figures(self):
        with tempfile.TemporaryDirectory() as d:
            src, out = os.path.join(d, "run"), os.path.join(d, "report")
            os.makedirs(src)
            write_member(src, "oed-a", "oedometer", oedometer_rows(),
                         {"e0": E0_SAMPLE, "E0": 1.17, "steps": 680000, "wall_time_s": 5000.0})
            full = report.oedometer_row(report.read_job(src, "oed-a"), {})
            with open(os.path.join(src, "recorded.json"), "w", encoding="utf-8") as f:
                json.dump([{"name": "oed-old", "source": "an old report", "rate": 1.0,
                            "stress_0.3": 3 * full["stress_0.3"]}], f)
            report.main(["report.py", out, src])
            with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
                text = f.read()
            self.assertIn("| oed-old (recorded) |", text)
            self.assertIn("read from an old report", text)
            # the rate: 2 and 1 -> 1.5 +- 0.71 over n = 2
            self.assertIn("| breakage rate on [0.15, 0.40] | 1.5 ± 0.71 (n=2) | 2 |", text)
            with open(os.path.join(out, "fig7_stress_strain.svg"), encoding="utf-8") as f:
                svg = f.read()
            self.assertIn("oed-a", svg)
            self.assertNotIn("oed-old", svg)

    def test_a_recorded_member_with_an_unknown_key_is_refused_by_name(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "recorded.json"), "w", encoding="utf-8") as f:
                json.dump([{"name": "oed-old", "source": "x", "stress_60": 1.0}], f)
            with self.assertRaises(SystemExit) as e:
                report.recorded_rows([d])
            self.assertIn("oed-old: unknown keys stress_60", str(e.exception.code))


if __name__ == "__main__":
    unittest.main()

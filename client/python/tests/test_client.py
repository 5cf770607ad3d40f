"""The Python client against a real dem-server (tests/server.py): a run submitted,
followed, its history read as dicts and as a DataFrame, its result downloaded; the
server's errors; a campaign of four tiny depositions whose stats and history are
checked against its table and the members' own histories, computed here; and the
package installed with pip. Run: python3 -m unittest discover -s client/python/tests"""

import io
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "src"))
sys.path.insert(0, HERE)

import tubedem  # noqa: E402
from server import DemServer  # noqa: E402

try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False

QUICK_RADIAL = {"kind": "radial", "name": "python radial", "threads": 1,
                "radial": {"plate_velocity": 0.2, "max_displacement": 0.0006}}
# Two shells falling in a 4 cm mould for 0.2 s, random orientations: about a second each,
# a different packing for each seed.
TINY_DEPOSITION = {"kind": "deposition", "threads": 1,
                   "deposition": {"clusters": 2, "mould_diameter": 0.04, "initial_speed": 0.0, "max_time": 0.2,
                                  "orientations": "random", "rest_kinetic_energy": 1e-2, "rest_time": 0.01},
                   "output": {"history_every": 0.001}}
CAMPAIGN = {"name": "python sweep", "base": TINY_DEPOSITION,
            "vary": [{"pointer": "/deposition/friction", "values": [0.05, 0.3]}], "seeds": 2}


def close(a, b):
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300)


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = DemServer("--workers", "2", "--max-threads", "1")
        cls.c = tubedem.Client(cls.server.url)
        made = cls.c.submit_campaign(CAMPAIGN)
        cls.campaign = cls.c.wait_campaign(made["id"], progress=False, poll=0.2, timeout=300)

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_run_submitted_followed_read_and_downloaded(self):
        run = self.c.submit(QUICK_RADIAL)
        bar = io.StringIO()
        done = self.c.wait(run["id"], progress=bar, poll=0.1, timeout=120)
        self.assertEqual(done["state"], "succeeded", done.get("error"))
        self.assertIn(f"run {run['id']} [", bar.getvalue())
        self.assertIn("100.0% succeeded", bar.getvalue().splitlines()[-1])
        rows = self.c.history(run["id"], columns=["plate_displacement", "plate_force"])
        self.assertGreater(len(rows), 10)
        self.assertEqual(set(rows[0]), {"plate_displacement", "plate_force"})
        full = self.c.history(run["id"])
        self.assertEqual(len(full), len(rows))
        self.assertEqual(full[5]["plate_force"], rows[5]["plate_force"])
        if HAVE_PANDAS:
            df = self.c.history(run["id"], frame=True)
            self.assertEqual(len(df), len(full))
            self.assertEqual(list(df.columns), list(full[0]))
            self.assertEqual(df["plate_force"].iloc[5], rows[5]["plate_force"])
        with tempfile.TemporaryDirectory() as d:
            path = self.c.download(run["id"], os.path.join(d, "r.h5"))
            with open(path, "rb") as f:
                self.assertEqual(f.read(8), b"\x89HDF\r\n\x1a\n")
            self.assertEqual(os.listdir(d), ["r.h5"], "no temporary file left")
        self.assertIn(run["id"], [r["id"] for r in self.c.runs(kind="radial")])

    def test_server_errors_raise_api_error_with_pointers(self):
        with self.assertRaises(tubedem.ApiError) as e:
            self.c.submit({"kind": "radial", "contact": {"kn": -1}})
        self.assertEqual(e.exception.status, 422)
        self.assertEqual([x["pointer"] for x in e.exception.errors], ["/contact/kn"])
        self.assertIn("/contact/kn: must be > 0", str(e.exception))
        with self.assertRaises(tubedem.ApiError) as e:
            self.c.submit_campaign({"base": TINY_DEPOSITION, "vary": [{"pointer": "/deposition/frictio", "values": [1]}]})
        self.assertEqual(e.exception.errors[0]["pointer"], "/vary/0/pointer")
        with self.assertRaises(tubedem.ApiError) as e:
            self.c.run("0123456789abcdef0123456789abcdef")
        self.assertEqual(e.exception.status, 404)
        with self.assertRaises(tubedem.ServerUnreachable):
            tubedem.Client("http://127.0.0.1:1", timeout=2).run("x")

    def test_campaign_stats_are_the_tables_moments(self):
        k = self.campaign
        self.assertEqual(k["state"], "succeeded")
        self.assertEqual(k["members_total"], 4)
        table = self.c.campaign_table(k["id"])
        self.assertEqual(len(table), 4)
        stats = self.c.campaign_stats(k["id"], fields=["number_density", "void_ratio"])
        self.assertEqual(len(stats), 4)  # two points x two fields
        for row in stats:
            mine = [t[row["field"]] for t in table
                    if t["/deposition/friction"] == row["/deposition/friction"] and t["state"] == "succeeded"]
            self.assertEqual(len(mine), 2)
            self.assertEqual(row["count"], 2)
            self.assertTrue(close(row["mean"], statistics.fmean(mine)), (row, mine))
            self.assertTrue(close(row["std"], statistics.stdev(mine)), (row, mine))  # sample, n - 1
            self.assertEqual((row["min"], row["max"]), (min(mine), max(mine)))
            self.assertEqual(row["failed"], 0)
        self.assertEqual(sorted({r["/deposition/friction"] for r in stats}), [0.05, 0.3])
        if HAVE_PANDAS:
            df = self.c.campaign_stats(k["id"], fields=["number_density", "void_ratio"], frame=True)
            self.assertEqual(len(df), len(stats))
            self.assertEqual(list(df["mean"]), [r["mean"] for r in stats])
            tf = self.c.campaign_table(k["id"], columns=["id", "seed", "number_density"], frame=True)
            self.assertEqual(list(tf.columns), ["id", "seed", "number_density"])
            self.assertEqual(sorted(tf["seed"]), [1, 1, 2, 2])
        self.assertIn(k["id"], [x["id"] for x in self.c.campaigns()])

    def test_campaign_history_band(self):
        k = self.campaign
        h = self.c.campaign_history(k["id"], "packing_height", x="time", points=11)
        self.assertEqual(len(h["x_values"]), 11)
        self.assertEqual(len(h["groups"]), 2)
        for g in h["groups"]:
            for i in range(11):
                vals = [m["values"][i] for m in g["members"] if m["values"][i] is not None]
                self.assertEqual(g["count"][i], len(vals))
                if len(vals) == 2:
                    self.assertTrue(close(g["mean"][i], statistics.fmean(vals)))
                    self.assertTrue(close(g["std"][i], statistics.stdev(vals)))
        if HAVE_PANDAS:
            df = self.c.campaign_history(k["id"], "packing_height", x="time", points=11, frame=True)
            self.assertEqual(len(df), 22)
            self.assertEqual(set(df.columns), {"/deposition/friction", "time", "count", "mean", "std"})

    def test_fig5_script_draws_one_point_per_friction_with_error_bars(self):
        """bench/campaigns/fig5.py on this campaign: an SVG with one mean per friction
        value at the stats' mean, and an error bar of +- the sample standard deviation."""
        import xml.etree.ElementTree as ET

        script = os.path.join(HERE, "..", "..", "..", "bench", "campaigns", "fig5.py")
        stats = self.c.get(f"/campaigns/{self.campaign['id']}/stats")
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "fig5.svg")
            md = os.path.join(d, "fig5.md")
            saved = os.path.join(d, "stats.json")
            r = subprocess.run([sys.executable, script, "--server", self.server.url, "--campaign", self.campaign["id"],
                                "-o", out, "--markdown", md, "--stats-out", saved], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("wrote", r.stdout)
            root = ET.parse(out).getroot()
            # The table: one row per friction value with the stats' mean n and its count;
            # the saved answer is the stats the figure was drawn from.
            with open(md, encoding="utf-8") as f:
                rows = [line for line in f if line.startswith("| 0")]
            with open(saved, encoding="utf-8") as f:
                self.assertEqual(json.load(f)["groups"], stats["groups"])
        ns = {"s": "http://www.w3.org/2000/svg"}
        means = root.findall(".//s:circle[@class='mean']", ns)
        bars = root.findall(".//s:g[@class='errorbar']", ns)
        self.assertEqual([float(m.get("data-x")) for m in means], [0.05, 0.3])
        self.assertEqual(len(bars), 2)
        self.assertEqual([row.split("|")[1].strip() for row in rows], ["0.05", "0.3"])
        for row, g in zip(rows, stats["groups"]):
            s = g["fields"]["number_density"]
            self.assertIn(f"{s['mean']:.6g} ± {s['std']:.2g} (n=2)", row)
        for m, b, g in zip(means, bars, stats["groups"]):
            s = g["fields"]["number_density"]
            self.assertEqual(float(m.get("data-mean")), s["mean"])
            self.assertEqual(int(m.get("data-count")), 2)
            self.assertTrue(close(float(b.get("data-high")) - float(b.get("data-low")), 2 * s["std"]))
            # Drawn where it says: the bar is centred on the point.
            ys = [float(line.get("y1")) for line in b.findall("s:line", ns)[1:]]
            self.assertAlmostEqual(sum(ys) / 2, float(m.get("cy")), delta=0.02)

    def test_pip_installs_the_package(self):
        """`pip install ./client/python` (without network: Debian's setuptools, no build
        isolation), into a folder, then imported from there."""
        if subprocess.run([sys.executable, "-m", "pip", "--version"], capture_output=True).returncode != 0:
            self.skipTest("no pip for this python3 (Debian: python3-pip)")
        with tempfile.TemporaryDirectory() as d:
            src = os.path.join(d, "src")
            shutil.copytree(os.path.join(HERE, ".."), src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
            target = os.path.join(d, "site")
            r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-build-isolation", "--no-deps",
                                "--no-index", "--target", target, src], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            r = subprocess.run([sys.executable, "-c", "import tubedem, sys; print(tubedem.__version__, tubedem.__file__)"],
                               capture_output=True, text=True, env={**os.environ, "PYTHONPATH": target}, cwd=d)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertTrue(r.stdout.startswith("0.1.0 " + target), r.stdout)


if __name__ == "__main__":
    unittest.main()

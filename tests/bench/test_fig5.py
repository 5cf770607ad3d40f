"""bench/campaigns/fig5.py: its table and the members it flags, from synthetic
GET /campaigns/ID/stats and /table answers (no server needed)."""

import importlib.util
import os
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
spec = importlib.util.spec_from_file_location("fig5", os.path.join(ROOT, "bench", "campaigns", "fig5.py"))
fig5 = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fig5)

P = "/deposition/friction"


def group(x, ns, h0s):
    k = len(ns)
    mean = lambda v: sum(v) / len(v)  # noqa: E731
    sd = lambda v: (sum((a - mean(v)) ** 2 for a in v) / (len(v) - 1)) ** 0.5 if len(v) > 1 else None  # noqa: E731
    return {"stage": "base", "point": {P: x}, "succeeded": k, "failed": 0,
            "fields": {"number_density": {"count": k, "mean": mean(ns), "std": sd(ns)},
                       "initial_height": {"count": k, "mean": mean(h0s), "std": sd(h0s)},
                       "packing_height": {"count": k, "mean": 1.0, "std": 0.0}}}


class Fig5Test(unittest.TestCase):
    stats = {"campaign": "c0ffee", "parameters": [P],
             "groups": [group(0.08, [150000.0, 152000.0], [0.14, 0.142]), group(0.02, [158800.0], [0.135])]}

    def test_the_table_is_sorted_by_friction_and_takes_h0_from_initial_height(self):
        md = fig5.markdown(self.stats, P, [])
        rows = [l for l in md.splitlines() if l.startswith("| 0")]
        self.assertEqual([r.split("|")[1].strip() for r in rows], ["0.02", "0.08"])
        self.assertIn("| 13.5 (n=1) |", rows[0])          # 0.135 m in cm, not packing_height's 100
        self.assertIn("+0.00 %", rows[0])                 # against Table 1's 158,800
        self.assertIn("151000 ± 1.4e+03 (n=2)", rows[1])
        self.assertIn("Every succeeded member came to rest", md)
        self.assertIn("not read here", fig5.markdown(self.stats, P))

    def test_members_stopped_at_max_time_are_named(self):
        table = {"columns": ["id", "stage", "kind", "state", "seed", P, "at_rest"],
                 "rows": [["a", "base", "deposition", "succeeded", 1, 0.08, True],
                          ["b", "base", "deposition", "succeeded", 3, 0.08, False],
                          ["c", "base", "deposition", "running", 2, 0.3, None],
                          ["d", "base", "deposition", "failed", 1, 0.3, False]]}
        flagged = fig5.unsettled(table, P)
        self.assertEqual(flagged, [(0.08, 3)])
        self.assertIn("without coming to rest (at_rest: false; counted above, their n is the plate's last "
                      "position): 0.08 seed 3.", fig5.markdown(self.stats, P, flagged))
        self.assertEqual(fig5.unsettled({"columns": ["id"], "rows": []}, P), [])


if __name__ == "__main__":
    unittest.main()

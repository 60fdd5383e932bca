"""The spm1d peer of benches/permutations.rs: spm1d 0.4.55's non-parametric anova1rm at 10,000
permutations on the same curves (needs numpy < 2; see tests/data/spm1d_reference.py)."""
import csv, os, time, warnings
import numpy as np
import spm1d

warnings.simplefilter("ignore")
rows = list(csv.DictReader(open(os.path.join(os.path.dirname(__file__), "anova_5x12.csv"))))
subjects = sorted({r["subject"] for r in rows})
conditions = sorted({r["condition"] for r in rows}, key=float)
q = max(int(r["node"]) for r in rows) + 1
y = np.zeros((len(subjects) * len(conditions), q))
for r in rows:
    y[subjects.index(r["subject"]) * len(conditions) + conditions.index(r["condition"]), int(r["node"])] = float(r["value"])
a = np.tile(np.arange(len(conditions)), len(subjects))
s = np.repeat(np.arange(len(subjects)), len(conditions))
times = []
for _ in range(3):
    t0 = time.perf_counter()
    f = spm1d.stats.nonparam.anova1rm(y, a, s)
    fi = f.inference(0.05, iterations=10000)
    times.append(time.perf_counter() - t0)
print(f"spm1d anova1rm 5x12x101, 10000 permutations: median {1e3 * sorted(times)[1]:.0f} ms, z* {fi.zstar:.4f}")

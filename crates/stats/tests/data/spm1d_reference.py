"""Writes spm1d_reference.json: spm1d 0.4.55's results on the curves in this folder.

Run with spm1d 0.4.55 and numpy < 2 (its non-parametric ANOVA fails under numpy 2):
    python3 -m venv /tmp/spm && /tmp/spm/bin/pip install spm1d==0.4.55 "numpy<2" scipy matplotlib
    /tmp/spm/bin/python spm1d_reference.py
Only spm1d's printed numbers are kept (spm1d is GPL; none of its code is used by legspring).
"""
import csv, json, warnings
import numpy as np
import spm1d

warnings.simplefilter("ignore")


def load(path):
    rows = [r for r in csv.DictReader(open(path)) if r["condition"].replace(".", "", 1).isdigit()]
    subjects = sorted({r["subject"] for r in rows})
    conditions = sorted({r["condition"] for r in rows}, key=float)
    q = max(int(r["node"]) for r in rows) + 1
    y = np.full((len(subjects), len(conditions), q), np.nan)
    for r in rows:
        v = r["value"]
        y[subjects.index(r["subject"]), conditions.index(r["condition"]), int(r["node"])] = float(v) if v else np.nan
    keep = np.all(np.isfinite(y), axis=(0, 1))
    first = int(np.argmax(keep))
    last = q - 1 - int(np.argmax(keep[::-1]))
    return y[:, :, first:last + 1], conditions, first


def dump(spm, spmi):
    return dict(
        z=spm.z.tolist(), zstar=float(spmi.zstar), df=[float(d) for d in spm.df], fwhm=float(spm.fwhm),
        clusters=[dict(ends=[float(e) for e in c.endpoints], p=float(c.P)) for c in spmi.clusters],
    )


out = {}
for name, path in [("smooth", "smooth_curves.csv"), ("sample", "sample_stiffness.csv")]:
    y, conditions, first = load(path)
    j, k, q = y.shape
    a, b = k - 1, 0
    res = dict(conditions=conditions, first_node=first)
    t = spm1d.stats.ttest_paired(y[:, a], y[:, b])
    res["ttest_paired"] = dict(dump(t, t.inference(0.05, two_tailed=True)), a=conditions[a], b=conditions[b])
    f = spm1d.stats.anova1rm(y.reshape(j * k, q), np.tile(np.arange(k), j), np.repeat(np.arange(j), k))
    res["anova1rm"] = dump(f, f.inference(0.05))
    x = np.tile([float(c) for c in conditions], j)
    r = spm1d.stats.regress(y.reshape(j * k, q), x)
    res["regress"] = dump(r, r.inference(0.05, two_tailed=True))
    if 2 ** (j - 1) >= 20:  # spm1d refuses fewer relabellings than 1 / alpha
        tn = spm1d.stats.nonparam.ttest_paired(y[:, a], y[:, b])
        tni = tn.inference(0.05, two_tailed=True, iterations=-1)
        res["ttest_paired_all_permutations"] = dict(zstar=float(tni.zstar), permutations=int(tni.nPermUnique))
    out[name] = res
json.dump(out, open("spm1d_reference.json", "w"), indent=1)

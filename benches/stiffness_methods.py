"""Each stiffness method (estimate::stiffness) against the simulator's truth: simulates a cohort
with --profile P (slip, linear, bell), runs it, and prints each method's error per condition
(BENCHMARKS.md, "Stiffness methods"). Usage: python3 benches/stiffness_methods.py P, with
LEGSPRING_BIN (default target/release/legspring); writes into /tmp/mb_P."""
import csv, glob, json, statistics as st, subprocess, sys, os
L=os.environ.get('LEGSPRING_BIN', 'target/release/legspring')
prof=sys.argv[1]; d=f'/tmp/mb_{prof}'
if not os.path.exists(d+'/c'):
    subprocess.run([L,'simulate','--out',d+'/c','--profile',prof,'--subjects','3','--conditions','1.2,1.8,2.4,3.0,3.6','--seconds','12'],check=True,capture_output=True)
if not os.path.exists(d+'/out'):
    subprocess.run([L,'run',d+'/c','--out',d+'/out'],check=True,capture_output=True)
rows=[r for r in csv.DictReader(open(d+'/out/stances.csv')) if not r['rejected_reason']]
cols=[c for c in rows[0] if c.startswith('k_')]
# truth: per trial, mean over hops of the truth stiffness (dimensionless) * m g / l_init
truth={}
for f in glob.glob(d+'/c/*/*_truth.json'):
    j=json.load(open(f)); stem=os.path.basename(f)[:-11]
    t=[float(r['stiffness']) for r in csv.DictReader(open(f[:-5]+'.csv')) if r['stiffness'] not in ('','nan')]
    truth[stem]=st.mean(t)*j['body_weight_n']/j['l_init_m']
errs={c:[] for c in cols}
for r in rows:
    stem=f"{r['subject']}_{r['condition']}_{r['trial']}"
    if stem not in truth: continue
    for c in cols:
        if r[c]: errs[c].append(100*(float(r[c])/truth[stem]-1))
print(prof, len(rows), 'stances')
for c in cols:
    e=errs[c]; print(f"  {c:34s} median {st.median(e):7.2f} %  range {min(e):7.2f} … {max(e):7.2f}")
print('  per condition (median %):', ' '.join(sorted({r['condition'] for r in rows}, key=float)))
for c in cols:
    out=[]
    for cond in sorted({r['condition'] for r in rows}, key=float):
        e=[100*(float(r[c])/truth[f"{r['subject']}_{r['condition']}_{r['trial']}"]-1) for r in rows if r['condition']==cond and r[c]]
        out.append(f"{st.median(e):6.1f}")
    print(f"  {c:34s}", ' '.join(out))

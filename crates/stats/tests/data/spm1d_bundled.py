"""legspring stats against spm1d 0.4.55 on spm1d's bundled 1-D datasets (BENCHMARKS.md): prints the
largest differences. Needs spm1d 0.4.55 and numpy < 2 (see spm1d_reference.py) and a built
legspring (LEGSPRING_BIN); writes a scratch CSV in the temporary folder."""
import numpy as np, spm1d, warnings, json, csv, subprocess, sys, os, tempfile
warnings.simplefilter('ignore')
L=os.environ.get('LEGSPRING_BIN', 'target/release/legspring')
B = os.path.join(tempfile.mkdtemp(), 'curves.csv')


def write(path, Y, subj, cond):
    with open(path,'w') as f:
        f.write('subject,condition,node,value\n')
        for y,s,c in zip(Y,subj,cond):
            for q,v in enumerate(y): f.write(f'S{s},{c},{q},{float(v)!r}\n')
def ours(path, *args):
    return json.loads(subprocess.run([L,'stats',path,'--json',*args],check=True,capture_output=True).stdout)
def cmp(name, spm, spmi, o):
    print(f"{name}: |dz| {np.abs(np.array(o['z'])-spm.z).max():.1e}  dz* {o['zstar']-spmi.zstar:.1e}  dfwhm {o['fwhm']-spm.fwhm:.1e}  df {o['df']} {list(spm.df)}  clusters {len(o['clusters'])}/{len(spmi.clusters)}", end='')
    for c,r in zip(o['clusters'], spmi.clusters):
        print(f"  ends {c['start_node']-r.endpoints[0]:.1e},{c['end_node']-r.endpoints[1]:.1e} p {c['p']-r.P:.1e}", end='')
    print()
for ds in [spm1d.data.uv1d.tpaired.PlantarArchAngle()]:
    YA,YB=ds.get_data(); J=YA.shape[0]
    write(B, np.r_[YA,YB], list(range(J))*2, ['A']*J+['B']*J)
    t=spm1d.stats.ttest_paired(YA,YB); cmp('tpaired '+type(ds).__name__, t, t.inference(0.05,two_tailed=True), ours(B,'--test','ttest_paired','--conditions','A,B'))
for ds in [spm1d.data.uv1d.anova1rm.SpeedGRFcategoricalRM(), spm1d.data.uv1d.anova1rm.Abdi2010()] if hasattr(spm1d.data.uv1d.anova1rm,'Abdi2010') else [spm1d.data.uv1d.anova1rm.SpeedGRFcategoricalRM()]:
    Y,A,S=ds.get_data()
    write(B, Y, S, A)
    f=spm1d.stats.anova1rm(Y,A,S); o=ours(B,'--test','anova1rm','--smoothness','spm1d'); cmp('anova1rm '+type(ds).__name__, f, f.inference(0.05), o)
for ds in [spm1d.data.uv1d.regress.SpeedGRF(), spm1d.data.uv1d.regress.SimulatedPataky2015c()]:
    Y,x=ds.get_data()
    write(B, Y, range(len(x)), x)
    r=spm1d.stats.regress(Y,x); cmp('regress '+type(ds).__name__, r, r.inference(0.05,two_tailed=True), ours(B,'--test','regress'))

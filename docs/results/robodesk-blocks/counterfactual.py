"""Counterfactual one-step choice under cost variants, from `scripts/trace_blocks.py --full` traces.

At every traced step, re-picks n* = argmin C over the SAME 40 samples with C rebuilt from the
logged sub-costs (Ĉ min-max normalised as in eq. 15, w_D as used), and reports how often the
re-picked first action's translation signs agree with the oracle's non-zero signs, and its
distance to the oracle-only action. One step only: later states are not re-simulated.

    python docs/results/robodesk-blocks/counterfactual.py docs/results/robodesk-blocks/traces/baseline/*.jsonl
"""
import json, sys
import numpy as np
def norm(c):
    c=np.asarray(c,float); lo,hi=np.nanmin(c),np.nanmax(c); return (c-lo)/(hi-lo) if hi>lo else 0*c
V={
 'base': lambda p,a,r,l,w: w*norm(p)+(1-w)*norm(a+r+l),
 'no_rep': lambda p,a,r,l,w: w*norm(p)+(1-w)*norm(a+l),
 'no_lost': lambda p,a,r,l,w: w*norm(p)+(1-w)*norm(a+r),
 'att_only': lambda p,a,r,l,w: w*norm(p)+(1-w)*norm(a),
 'kn_only': lambda p,a,r,l,w: norm(a+r+l),
 'att_only_kn': lambda p,a,r,l,w: norm(a),
 'pix_only': lambda p,a,r,l,w: norm(p),
 'rep.25': lambda p,a,r,l,w: w*norm(p)+(1-w)*norm(a+0.25*r+l),
 'rep.25_l.02': lambda p,a,r,l,w: w*norm(p)+(1-w)*norm(a+0.25*r+0.2*l),
}
res={(ph,k):[] for ph in ('place','entity') for k in V}
for f in sys.argv[1:]:
    rows=[json.loads(x) for x in open(f)][1:]
    for r in rows:
        if 'all_pixel' not in r or 'all_attraction' not in r or all(v is None for v in r['all_attraction']) or all(v is None for v in r['all_pixel']): continue
        A=np.array(r['first_actions'])[:,:3]; o=np.array(r['oracle_action'][:3])
        p,a,rp,l=(np.array([np.nan if v is None else v for v in r['all_'+k]]) for k in ('pixel','attraction','repulsion','lost'))
        w=r['w_pixel']
        for k,fn in V.items():
            c=fn(p,a,rp,l,w); i=int(np.nanargmin(c))
            # agreement: dot of chosen translation with oracle signs / (|o|) per axis mean
            nz=o!=0
            agree=float(np.mean(np.sign(A[i][nz])==np.sign(o[nz]))) if nz.any() else np.nan
            ph='place' if r.get('subgoal_object')=='subgoal_next' else 'entity'
            res[(ph,k)].append((agree, float(np.linalg.norm(A[i]-o))))
for (ph,k),v in res.items():
    if not v: continue
    v=np.array(v); print(f'{ph:6s} {k:12s} n={len(v)} sign-agree={np.nanmean(v[:,0]):.2f} dist-to-oracle={v[:,1].mean():.2f}')

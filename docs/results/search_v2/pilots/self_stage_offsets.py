"""Hand-set stage offsets on the self best_fixed (issue 20): what the stage alone gives on the 42 training
episodes, a floor to judge the self oracle's CMA-ES search by. Offsets: the slave's (horizontal,
vertical) U_B at stages 5, 6, 7, added to best_fixed's.

    PYTHONPATH=. python docs/results/search_v2/pilots/self_stage_offsets.py A C

It ran on the plane-grouped self search (horizontal, vertical; self_stage_offsets.log). Since d790642 the
self references are per axis: run it at 83a636c, where self_best_fixed.pkl is the 4-entry plane vector.
"""
import pickle, numpy as np, sys, time
from benchmarks.spastic_search import training_episodes, episode_score, oracle_start
d=pickle.load(open("docs/results/search_v2/self_best_fixed.pkl","rb"))
x0=oracle_start("self", d["best_x"])
eps=training_episodes("self")
cands={"A":[1.0,0.5, 0.3,0.0, -0.3,-0.5], "B":[1.7,0.9, 0.7,-0.1, -0.3,-1.1], "C":[0.5,0.3, 0.0,0.0, -0.3,-0.3]}
for name in sys.argv[1:]:
    x=x0.copy(); x[-6:]=cands[name]
    t=time.time(); s=[episode_score("self","oracle",tuple(map(float,x)),e) for e in eps]
    by={st: np.mean([v for v,e in zip(s,eps) if e.stage==st]) for st in (5,6,7)}
    print(name, round(float(np.mean(s)),4), {k: round(float(v),4) for k,v in by.items()}, round(time.time()-t), flush=True)
x=x0.copy(); s=[episode_score("self","oracle",tuple(map(float,x)),e) for e in eps]
print("start", round(float(np.mean(s)),4), {st: round(float(np.mean([v for v,e in zip(s,eps) if e.stage==st])),4) for st in (5,6,7)})

"""One S8 stage-5 abduction episode (seed 1337945351) under a v2 active reference, every 4th step: the slave's
state features (spasm, reflex, end range, slack), its action (U_B x y z, U_K x y z), its handle force and
the phases (issue 20 diagnosis; active_end_range_slopes.log's trace).

    python docs/results/search_v2/pilots/active_oracle_trace.py oracle|nominal|best_fixed
"""
import numpy as np, gymnasium as gym, bilateral_env
from controllers.references import make_spastic_reference, state_features
import sys
pol=sys.argv[1]
env=gym.make("BilateralActiveAbduction-v2", subject="S8", stage=5)
p=make_spastic_reference(pol,"active")
obs,info=env.reset(seed=1337945351)
if getattr(p,"privileged",False): p.observe(info)
for k in range(80):
    a,_=p.predict(obs); obs,r,term,trunc,info=env.step(a)
    if getattr(p,"privileged",False): p.observe(info)
    f=state_features(info)[1]
    if k%4==0 or term: print(k, "feat", f.round(2), "a_slave", np.asarray(a).reshape(-1)[6:].round(2) if np.asarray(a).size==12 else a, "F", np.round(np.asarray(info["force"]).reshape(2,-1)[1],1), "phase", info["phase"], term)
    if term: print(info["safety_stop"]); break

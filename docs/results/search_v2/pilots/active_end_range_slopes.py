"""The installed active v2 oracle with its slave's end-range slopes replaced (issue 20 diagnosis, not a
reference): scored on the 42 training episodes or on the held-out S8 stage-5 episodes, where the oracle
and its students meet the range guard and fuzzy and nominal do not.

    python docs/results/search_v2/pilots/active_end_range_slopes.py SLOPE_B SLOPE_K heldout|train

SLOPE_B nan keeps the searched damping slope."""
import dataclasses, sys
import numpy as np
from benchmarks.spastic_search import training_episodes
from engine.rollout import rollout_by_id
from controllers.references import SpasticReferencesConfig, PhaseStateOracle, Slope

slope_b, slope_k = float(sys.argv[1]), float(sys.argv[2]); which = sys.argv[3]
refs = SpasticReferencesConfig.load().family("active").oracle
slave = refs["slave"]
feats = dict(slave.features); feats["end_range"] = Slope(slope_b if slope_b == slope_b else feats["end_range"].damping, slope_k)
sched = {"master": refs["master"], "slave": dataclasses.replace(slave, features=feats)}
if which == "train":
    eps = [(e.env_id, e.subject, e.stage, e.seed) for e in training_episodes("active")]
else:
    import pandas as pd
    d = pd.read_csv("docs/results/benchmark_v2_active/episodes.csv")
    d = d[(d.policy == "oracle") & (d.subject == "S8") & (d.stage == 5)]
    eps = list(d[["env_id", "subject", "stage", "seed"]].itertuples(index=False, name=None))
scores, stops = [], 0
for env_id, subject, stage, seed in eps:
    r = rollout_by_id(env_id, PhaseStateOracle(sched), int(seed), subject=subject, stage=int(stage))
    scores.append(r.score); stops += r.safety_stop is not None
    if r.safety_stop is not None:
        print(f"  stop: {env_id} {subject} stage {stage} seed {seed} at step {r.steps}: {r.safety_stop}", flush=True)
print(f"slope_b {slope_b} slope_k {slope_k} {which}: mean {np.mean(scores):.4f} over {len(scores)}, stops {stops}", flush=True)

"""A family's best-so-far oracle and best_fixed on the 42 training episodes: mean score, shortest episode, stops.

    PYTHONPATH=. python docs/results/search_v2/pilots/training_stops.py self   # checkpoints copied to /tmp/prov/ckpt
"""
import pickle
import sys

from benchmarks.spastic_search import policy_of, training_episodes
from engine.rollout import rollout_by_id

fam = sys.argv[1]
for kind in ("oracle", "best_fixed"):
    with open(f"/tmp/prov/ckpt/{fam}_{kind}.pkl", "rb") as f:
        x = pickle.load(f)["best_x"]
    rows = []
    for ep in training_episodes(fam):
        r = rollout_by_id(ep.env_id, policy_of(fam, kind, x), ep.seed, subject=ep.subject, stage=ep.stage)
        reason = r.safety_stop
        rows.append((ep.subject, ep.stage, ep.seed, ep.env_id, r.steps, round(r.score, 4), reason))
    stopped = [row for row in rows if row[-1]]
    print(kind, "mean", sum(r[5] for r in rows) / len(rows), "min steps", min(r[4] for r in rows), "stopped", stopped)

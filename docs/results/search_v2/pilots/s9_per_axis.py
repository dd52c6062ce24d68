"""Self's held-out stop under the per-axis searches' current best (self_best_fixed.pkl, self_oracle.pkl): the
episode where the plane oracle and limp stop (S9, stage 7, BilateralSelfMimic-v2, seed 2472764687), its
score, steps and stop per reference.

    .venv/bin/python docs/results/search_v2/pilots/s9_per_axis.py
"""
import pickle
from pathlib import Path

from benchmarks import spastic_search as ss
from engine.rollout import rollout_by_id

FOLDER = Path(__file__).parents[1]
for kind in ("best_fixed", "oracle"):
    state = pickle.loads((FOLDER / f"self_{kind}.pkl").read_bytes())
    best = min(h["generation"] for h in state["history"] if h["best_so_far"] == round(state["best_score"], 6))
    result = rollout_by_id("BilateralSelfMimic-v2", ss.policy_of("self", kind, state["best_x"]), 2472764687,
                           subject="S9", stage=7)
    print(f"self {kind}: {len(state['history'])} generations, best {state['best_score']:.4f} (first at generation "
          f"{best}); S9 held-out {result.score:.4f}, {result.steps} steps, stop {result.safety_stop}")

import sys, time
from pathlib import Path
from benchmarks import spastic_search as ss
fam = "active"
eps = [ss.TrainingEpisode(ss.SPASTIC_FAMILIES[fam][i % 2], s, st, 1000) for i, (s, st) in enumerate([(s, st) for s in ("S1","S3","S5","S7") for st in (5,6,7)])]
budgets = {"best_fixed": ss.Budget(popsize=8, generations=6), "oracle": ss.Budget(popsize=12, generations=6)}
doc = ss.search([fam], Path("/tmp/pilot_active.yaml"), Path("/tmp/pilot_ck_active"), budgets, 2, episodes={fam: eps})

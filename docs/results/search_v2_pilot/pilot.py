import sys, time
from pathlib import Path
from benchmarks import spastic_search as ss
fam = sys.argv[1]
eps = [ss.TrainingEpisode(ss.SPASTIC_FAMILIES[fam][i % 2], s, st, 1000) for i, (s, st) in enumerate([(s, st) for s in ("S1","S3","S5","S7") for st in (5,6,7)])]
budgets = {"best_fixed": ss.Budget(popsize=8, generations=int(sys.argv[2])), "oracle": ss.Budget(popsize=10, generations=int(sys.argv[3]))}
t = time.time()
doc = ss.search([fam], Path(f"/tmp/pilot_{fam}.yaml"), Path(f"/tmp/pilot_ck_{fam}"), budgets, 2, episodes={fam: eps})
print(doc["search"]["families"][fam]["best_fixed"]["training_score"], doc["search"]["families"][fam]["oracle"]["training_score"], time.time() - t)

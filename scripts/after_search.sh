#!/usr/bin/env bash
# What follows a finished v2 reference search for one family (issues 20 and 21), in order, each step
# skipped where its output is already there, so the same command resumes after an interruption:
#   1. install the family's references into bilateral_env/configs/references_v2.yaml (search-references
#      on the finished checkpoints: it runs no generation, replaces the family's and keeps the others);
#   2. the held-out v2 benchmark of the six references (store runs/benchmark_v2, reused by later runs);
#   3. check-best-fixed (issue 20: no per-arm or per-axis constant beats best_fixed by > 0.02);
#   4. three distilled students (agents/configs/distill_FAMILY_v2.yaml, seeds 0-2, one after another);
#   5. PPO fine-tuned from the seed-0 student: finetune_active_v2.yaml's set-up with the family's v2 ids
#      and that student (--set; a shipped config names a model file that exists), its training capped at
#      issue 21's 20 minutes less the student's wall time and FINETUNE_EVAL_S for its evaluation;
#   6. the held-out benchmark again with the students, the fine-tuned student and the committed plain RL
#      baselines (docs/results/baselines_v2).
#
#     scripts/after_search.sh passive            # or self (active: its store rebuilt on a fresh machine)
#
# Run with nothing else on the machine where the timings are reported: the searches of other families
# are paused for steps 4 and 5 (pause_searches).
set -euo pipefail
FAMILY="${1:?usage: scripts/after_search.sh passive|self|active}"
cd "$(dirname "$0")/.."
# shellcheck source=/dev/null
source scripts/ensure_env.sh
BENCH=.venv/bin/bilateral-bench
STORE=runs/benchmark_v2
REFERENCES=(limp nominal stiff best_fixed fuzzy oracle)
RUN_BUDGET_S=1200    # issue 21: 20 minutes of wall time per training run, distillation and fine-tuning together
FINETUNE_EVAL_S=120  # the fine-tune's held-out evaluation after its training (1-2 min in the active run)
say() { echo "$(date -Is) after_search $FAMILY: $*"; }
# Steps 4 and 5 are timed runs (issue 21: 20 minutes of wall time each) and get the two cores: the other
# families' searches still running (scripts/search_queue.sh) are paused, by process group, for them
# (SIGSTOP; their generation in flight counts the pause in its wall time) and continued after, or on exit.
PAUSED_GROUPS=()
# The search processes themselves: a python running bilateral-bench's search-references (not a shell or a
# tool whose arguments name it).
SEARCH_PATTERN='^[^ ]*python[^ ]* [^ ]*bin/bilateral-bench search-references --patient v2'
pause_searches() {
  local pid group own
  own=$(ps -o pgid= -p $$ | tr -d ' ')
  for pid in $(pgrep -f "$SEARCH_PATTERN" || true); do
    group=$(ps -o pgid= -p "$pid" 2>/dev/null | tr -d ' ' || true)   # empty if it has ended since
    if [ "$group" = "$own" ]; then
      say "a search (pid $pid) runs in this script's own process group: not paused"
    elif [ -n "$group" ]; then
      PAUSED_GROUPS+=("$group")
    fi
  done
  if [ ${#PAUSED_GROUPS[@]} -eq 0 ]; then
    say "no search to pause: the timed runs have the machine"
    return 0
  fi
  mapfile -t PAUSED_GROUPS < <(printf '%s\n' "${PAUSED_GROUPS[@]}" | sort -u)
  for group in "${PAUSED_GROUPS[@]}"; do kill -STOP -- "-$group" 2>/dev/null || true; done
  say "paused the searches (process groups ${PAUSED_GROUPS[*]}) for the timed runs;" \
      "if this script dies unhandled, continue them with: kill -CONT -- -PGID"
}
continue_searches() {
  [ ${#PAUSED_GROUPS[@]} -eq 0 ] && return 0
  for group in "${PAUSED_GROUPS[@]}"; do kill -CONT -- "-$group" 2>/dev/null || true; done
  say "continued the searches (process groups ${PAUSED_GROUPS[*]})"
  PAUSED_GROUPS=()
}
trap continue_searches EXIT

# Both searches must have ended (their budget: FIXED_GENERATIONS and ORACLE_GENERATIONS, the generations the
# warm searches were given, 15 and 20 unless set; set them to a resumed search's larger budget; or cma's own
# stop) before anything is built on them. Step 1 resumes them with --warm-start plane: every per-axis
# search starts from its plane checkpoint (docs/results/search_v2/README.md, sixth session).
.venv/bin/python - "$FAMILY" "${FIXED_GENERATIONS:-15}" "${ORACLE_GENERATIONS:-20}" <<'EOF'
import fcntl, pickle, sys
family, budgets = sys.argv[1], dict(zip(("best_fixed", "oracle"), map(int, sys.argv[2:])))
for kind, budget in budgets.items():
    path = f"docs/results/search_v2/{family}_{kind}.pkl"
    try:   # a queued search holds its lock while it runs (scripts/search_queue.sh)
        with open(f"docs/results/search_v2/.{family}_{kind}.lock", "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        sys.exit(f"{path}: its search is still running (scripts/search_queue.sh holds its lock)")
    try:
        state = pickle.load(open(path, "rb"))
    except FileNotFoundError:
        sys.exit(f"{path}: no per-axis {kind} search yet: start it (search-references --warm-start plane)")
    done, stop = len(state["history"]), state["es"].stop()
    if done < budget and not stop:
        sys.exit(f"{path}: the search is at generation {done} of {budget}: resume it first")
    print(f"{path}: {done} generations, best {state['best_score']:.4f}, stop {dict(stop) or 'budget'}")
EOF

if pgrep -f "$SEARCH_PATTERN.* --families $FAMILY( |$)" > /dev/null; then
  echo "a $FAMILY search is still running (pgrep -af search-references): let it end first" >&2
  exit 1
fi

say "1. references"
# Written from the finished checkpoints (no generation runs; each budget the generations they ran) into a
# scratch file, and installed only if the family's references differ from the installed ones (an earlier
# search's, e.g. active's plane-grouped ones): the installed file enters every reference episode's key in
# the benchmark store, so rewriting it unchanged would rerun them.
budgets=$(.venv/bin/python -c "
import pickle
print(' '.join(str(len(pickle.load(open(f'docs/results/search_v2/${FAMILY}_{k}.pkl', 'rb'))['history']))
               for k in ('best_fixed', 'oracle')))")
scratch=$(mktemp -d)
cp bilateral_env/configs/references_v2.yaml "$scratch/references_v2.yaml"
# shellcheck disable=SC2086  # two generation counts
"$BENCH" search-references --patient v2 --families "$FAMILY" --generations $budgets --warm-start plane \
  --checkpoints docs/results/search_v2 --out "$scratch/references_v2.yaml"
if .venv/bin/python -c "
import sys, yaml
new, old = (yaml.safe_load(open(p))['families'].get('$FAMILY') for p in sys.argv[1:])
sys.exit(0 if new == old else 1)" "$scratch/references_v2.yaml" bilateral_env/configs/references_v2.yaml; then
  say "the installed $FAMILY references are the checkpoints' already"
else
  cp "$scratch/references_v2.yaml" bilateral_env/configs/references_v2.yaml
  say "installed the $FAMILY references ($budgets generations)"
fi
rm -r "$scratch"

say "2. held-out references"
"$BENCH" benchmark --patient v2 --families "$FAMILY" --policies "${REFERENCES[@]}" --out "$STORE" --workers 2

say "3. check-best-fixed"
"$BENCH" check-best-fixed --patient v2 --benchmark "$STORE" --families "$FAMILY" --out runs/check_best_fixed_v2

say "4. students"
pause_searches
for seed in 0 1 2; do
  out="runs/distill_spastic_${FAMILY}_seed${seed}"
  if [ -f "$out/model.zip" ]; then continue; fi
  resume=(); [ -f "$out/checkpoints/state.json" ] && resume=(--resume)   # a run cut before its first checkpoint starts again
  "$BENCH" distill --config "agents/configs/distill_${FAMILY}_v2.yaml" --set "seed=$seed" --out "$out" "${resume[@]}"
done

say "5. fine-tuning the seed-0 student"
student=runs/distill_spastic_${FAMILY}_seed0
finetune=runs/finetune_spastic_${FAMILY}_seed0
if [ ! -f "$finetune/model.zip" ]; then
  minutes=$(.venv/bin/python - "$student/metadata.json" "$RUN_BUDGET_S" "$FINETUNE_EVAL_S" <<'EOF'
import json, sys
wall = json.load(open(sys.argv[1]))["wall_s_total"]
left = float(sys.argv[2]) - wall - float(sys.argv[3])
if left < 120:
    sys.exit(f"{sys.argv[1]}: the student took {wall:.0f} s, leaving {left:.0f} s of the run's budget to fine-tune")
print(f"{left / 60:.2f}")
EOF
)
  say "the student took its share; fine-tuning stops at $minutes min of training"
  ids=$(.venv/bin/python -c "from bilateral_env import SPASTIC_FAMILIES; print('[' + ', '.join(SPASTIC_FAMILIES['$FAMILY']) + ']')")
  resume=(); [ -f "$finetune/checkpoints/latest.json" ] && resume=(--resume)
  "$BENCH" train --config agents/configs/finetune_active_v2.yaml --set "env_ids=$ids" \
    --set "init_from=$student/model.zip" --set "max_train_minutes=$minutes" --out "$finetune" "${resume[@]}"
fi

continue_searches
say "6. held-out learned agents"
agents=()
for model in runs/distill_spastic_"${FAMILY}"_seed?/model.zip runs/finetune_spastic_"${FAMILY}"_seed?/model.zip \
             docs/results/baselines_v2/baseline_spastic_"${FAMILY}"_{ppo,residual}_seed?/model.zip; do
  [ -f "$model" ] && agents+=("$model")
done
"$BENCH" benchmark --patient v2 --families "$FAMILY" --policies "${REFERENCES[@]}" "${agents[@]}" --out "$STORE" --workers 2
say "done: $STORE/report.md"

#!/usr/bin/env bash
# Issue 20's per-axis reference searches, queued: each family's best_fixed and oracle searches (warm from
# the plane checkpoints, so the two are independent) as one job each, JOBS at a time (xargs -P), in the
# order that finishes whole families first (FAMILIES, default "self passive active"), the longer oracle before
# best_fixed.
# A job resumes its checkpoint and returns at once if that search has ended, so the same command picks
# the queue up again after a session's end. Each job holds a lock on its checkpoint (flock), so a search
# is never run twice at once from this script; a job whose lock is held is skipped. A search started by
# hand takes no lock: stop it (kill -- -PGID) before starting the queue.
#
#     scripts/search_queue.sh [WORKTREE]     # default /work/search, a checkout of the commit to run
#     FAMILIES="passive active" scripts/search_queue.sh   # those families only, in that order
#     WORKERS=2 JOBS=1 scripts/search_queue.sh   # one search at a time on both cores (the same scores:
#                                                # each episode's score does not depend on the pool)
#
# The code runs from WORKTREE (a detached checkout: edits in this checkout do not reach a running search);
# the checkpoints, the log and the references files are this checkout's docs/results/search_v2/. The
# queue runs at nice 10 in its own autogroup, so foreground work here takes the cores it needs.
set -euo pipefail
SELF="$(cd "$(dirname "$0")" && pwd)/$(basename "$0")"   # the jobs call it again, from the checkout's root
cd "$(dirname "$0")/.."
RESULTS="$(pwd)/docs/results/search_v2"
export GENERATIONS="${GENERATIONS:-15 20}"   # best_fixed, oracle: the warm budgets (search_v2 README)
read -r -a BUDGETS <<< "$GENERATIONS"

if [ "${1:-}" = "--job" ]; then   # one search: --job FAMILY KIND (WORKTREE from the environment)
  family=$2 kind=$3
  exec 9>"$RESULTS/.${family}_${kind}.lock"
  if ! flock -n 9; then
    echo "[queue $(date -u +%FT%T)] $family $kind: its lock is held, skipped" >> "$RESULTS/search.log"
    exit 0
  fi
  echo "[queue $(date -u +%FT%T)] $family $kind: started (generations ${BUDGETS[*]}, code at" \
       "$(git -C "$WORKTREE" rev-parse --short HEAD))" >> "$RESULTS/search.log"
  PYTHONPATH="$WORKTREE" nice -n 10 "$WORKTREE/.venv/bin/bilateral-bench" search-references --patient v2 \
    --families "$family" --kinds "$kind" --warm-start plane --generations "${BUDGETS[@]}" \
    --workers "${WORKERS:-1}" --checkpoints "$RESULTS" --out "$RESULTS/references_v2_${family}.yaml" \
    >> "$RESULTS/search.log" 2>&1 ||
    echo "[queue $(date -u +%FT%T)] $family $kind: ended with status $?" >> "$RESULTS/search.log"
  exit 0
fi

export WORKTREE="${1:-/work/search}"
if [ ! -x "$WORKTREE/.venv/bin/bilateral-bench" ]; then
  echo "$WORKTREE: no checkout with a .venv; make one:" >&2
  echo "  git worktree add --detach $WORKTREE main && ln -s $(pwd)/.venv $WORKTREE/.venv" >&2
  exit 1
fi
for family in ${FAMILIES:-self passive active}; do
  case $family in
    self|passive|active) ;;
    *) echo "FAMILIES: unknown family $family (self, passive, active)" >&2; exit 1 ;;
  esac
done
for family in ${FAMILIES:-self passive active}; do printf '%s oracle\n%s best_fixed\n' "$family" "$family"; done |
  setsid xargs -r -P "${JOBS:-2}" -L 1 "$SELF" --job >> "$RESULTS/search.log" 2>&1 &
queue=$!
sleep 1   # setsid has made the queue's session (and autogroup) by now
{ echo 10 > "/proc/$queue/autogroup"; } 2>/dev/null || true   # that autogroup at nice 10
echo "queue started (xargs pid $queue); its log: $RESULTS/search.log"

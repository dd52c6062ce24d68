#!/bin/bash
# bilateral-bench perf of this checkout beside another one (issue 23: beside e1f6676), alternating,
# two rounds; then the iPAM env's steps/s against the other tree's iPAM id, three rounds. Each side
# runs its own tree's code, from its root, with this checkout's virtual environment. The README's figures
# were measured with every other job paused (kill -STOP -PGID, then kill -CONT -PGID after): on a shared
# 2-core machine the ratios move with the load.
#
#     scripts/perf_ab.sh /path/to/e1f6676-checkout IpamHandToMouth-v0
set -euo pipefail
other=$(cd "$1" && pwd); other_ipam=${2:-IpamHandToMouth-v0}
here=$(cd "$(dirname "$0")/.." && pwd)
v0="BilateralActive-v0 BilateralPassive-v0 BilateralSelfMimic-v0 BilateralSelfCooperative-v0"
for round in 1 2; do
  (cd "$other" && PYTHONPATH="$other" "$here/.venv/bin/bilateral-bench" perf --envs $v0 --steps 300 --repeats 3 \
      --no-fuzzy --no-recording)
  (cd "$here" && PYTHONPATH="$here" .venv/bin/bilateral-bench perf --envs $v0 BilateralActive-v2 BilateralPassive-v2 \
      BilateralSelfMimic-v2 IpamHandToMouth-v1 --steps 300 --repeats 3 --no-fuzzy --no-recording)
done
for round in 1 2 3; do   # the other tree may have no such script: this one's, on its code
  (cd "$other" && PYTHONPATH="$other" "$here/.venv/bin/python" "$here/scripts/ipam_steps_per_s.py" "$other_ipam")
  (cd "$here" && PYTHONPATH="$here" .venv/bin/python scripts/ipam_steps_per_s.py IpamHandToMouth-v1)
done

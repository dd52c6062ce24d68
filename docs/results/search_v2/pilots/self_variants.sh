cd /work/main
C=("limp" "master -1, slave +0" "master -1, slave +1")
for v in '{"spastic": {"slack_error_mm": 60}}' '{"spastic": {"side_time_factor": [1.0, 1.3]}}' '{"spastic": {"stages": {"5": {"slack_floor": 0.05}, "6": {"slack_floor": 0.1}, "7": {"slack_floor": 0.2}}, "slack_error_mm": 60}}'; do
  PYTHONPATH=$PWD nice -n 5 .venv/bin/python scripts/headroom_pilot.py --family self --subjects S2 S5 --patient "$v" --only "${C[@]}" 2>&1 | cut -c1-60
done

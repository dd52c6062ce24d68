cd /work/main
C=("nominal" "half stiff" "stiff")
for v in '{}' '{"spastic": {"stages": {"6": {"end_range_fraction": 0.85}, "7": {"end_range_fraction": 0.95}}}}'; do
  PYTHONPATH=$PWD nice -n 5 .venv/bin/python scripts/headroom_pilot.py --family passive --subjects S2 S5 --patient "$v" --only "${C[@]}" 2>&1 | cut -c1-120
done

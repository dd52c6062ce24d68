"""Pilot (issue 20, self): the action's damping floor lowered to argv[1] N s/m (configs override); the master's B
over six values with the slave at 775 N s/m, on 12 training episodes (S2, S5); per-phase buckets (1 move, 2 hold)
of the master's hand, each given its best B: an optimistic bound on a phase schedule.

    PYTHONPATH=$PWD python docs/results/search_v2/pilots/self_damping_floor.py 60
"""
import dataclasses, sys, numpy as np, gymnasium as gym, bilateral_env
from bilateral_env.physics import default_configs
from bilateral_env.layout import action_from_gains
from benchmarks.spastic_search import training_episodes
lo = float(sys.argv[1]); slave_b = 775.0
base = default_configs()
cfg = dataclasses.replace(base, admittance=dataclasses.replace(base.admittance, damping_range=(lo, 3000.0)))
def u_of(b): return 2 * np.log(b / lo) / np.log(3000.0 / lo) - 1
master_bs = [lo, lo * 1.5, lo * 2.25, 200.0, 300.0, 450.0]
eps = [e for e in training_episodes("self") if e.subject in ("S2", "S5")]
tot = {b: 0.0 for b in master_bs}; bk = {}; cnt = {}; stops = {b: 0 for b in master_bs}; jerk = {b: 0.0 for b in master_bs}; inten = {b: 0.0 for b in master_bs}
for e in eps:
    runs = {}
    for b in master_bs:
        env = gym.make(e.env_id, subject=e.subject, stage=e.stage, configs=cfg)
        env.reset(seed=e.seed)
        a = action_from_gains(np.array([[u_of(b)] * 3, [u_of(slave_b)] * 3]), np.zeros((2, 3))).astype(np.float32)
        rs, ph = [], []
        while True:
            _, r, te, tr, info = env.step(a)
            rs.append(r); ph.append(int(info["phase"][0]))
            jerk[b] += info.get("metric_jerk_m_s3", 0.0); inten[b] += info.get("metric_intention_mm", 0.0)
            if te or tr: break
        if info.get("safety_stop"): stops[b] += 1
        runs[b] = (np.array(rs), ph)
    n = max(len(r[0]) for r in runs.values()); ref = runs[200.0][1]; ref = ref + [ref[-1]] * (n - len(ref))
    for b, (rs, _) in runs.items():
        rs = np.pad(rs, (0, n - len(rs))); tot[b] += rs.sum()
        for k in range(n):
            bk.setdefault(ref[k], {x: 0.0 for x in master_bs})[b] += rs[k]
    for k in range(n): cnt[ref[k]] = cnt.get(ref[k], 0) + 1
N = len(eps)
print(f"floor {lo}: master B -> score / stops / jerk-sum / intention-sum")
for b in master_bs: print(f"  B {b:7.1f} (U {u_of(b):+.2f}): {tot[b]/N:.4f}  stops {stops[b]}  jerk {jerk[b]/N:.0f} intention {inten[b]/N:.0f}")
bound = 0
for ph, s in bk.items():
    best = max(s, key=s.get); bound += s[best] / N
    print(f"  phase {ph}: {cnt[ph]} steps, best B {best:.0f}: {s[best]/N:.4f}; " + ", ".join(f"{b:.0f}: {v/N:.4f}" for b, v in s.items()))
print(f"  phase-wise best {bound:.4f}, best constant {max(tot.values())/N:.4f}")

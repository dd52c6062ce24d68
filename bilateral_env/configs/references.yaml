# The benchmark's searched references (controllers/references.py), written by
# `bilateral-bench search-references` (benchmarks/search_references.py: the grid, the training
# patients and the coordinate descent are described there). Do not edit by hand: rerun it.
search:
  command: bilateral-bench search-references
  commit: b3df2d4
  grid:
  - -1.0
  - -0.5
  - 0.0
  - 0.5
  - 1.0
  subjects:
  - S2
  - S6
  stages:
  - 5
  - 6
  - 7
  seeds:
  - 100
  sweeps:
    passive: 1
    active: 2
    self: 1
  wall_s: 693.7
  training_scores:
    passive:
      best_fixed: -0.139357
      oracle: -0.139357
    active:
      best_fixed: -0.490356
      oracle: -0.257831
    self:
      best_fixed: -0.619115
      oracle: -0.602767
families:
  passive:
    best_fixed:
      damping: 1.0
      stiffness: 1.0
    oracle:
      rest:
        damping: 1.0
        stiffness: 1.0
      spasm:
        damping: 1.0
        stiffness: 1.0
  active:
    best_fixed:
      damping: -0.5
      stiffness: 0.0
    oracle:
      rest:
        damping: 1.0
        stiffness: 1.0
      move:
        damping: -1.0
        stiffness: -0.5
      hold:
        damping: -1.0
        stiffness: -1.0
      spasm:
        damping: 1.0
        stiffness: 0.0
  self:
    best_fixed:
      damping: -1.0
      stiffness: 0.0
    oracle:
      move:
        damping: -1.0
        stiffness: 0.0
      hold:
        damping: -1.0
        stiffness: 0.0
      spasm:
        damping: 1.0
        stiffness: 0.0

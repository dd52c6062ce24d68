# Fuzzy adaptation scheme of paper 000 (section II.B, Fig. 4, Table 1, eq. (6)), loaded into
# controllers.fuzzy.FuzzyConfig. The rule table is Table 1 of the paper and lives in the code
# (controllers.fuzzy.RULE_TABLE); everything below is a stated assumption, because the paper gives
# no membership centres or widths and no normalisation ranges. To be calibrated against Tables 4-8.
#
# Universe: E, EC and U are all normalised to [-1, 1]; inputs outside it are saturated to the edge.
#
# Output: U in [-1, 1] is turned into delta B and delta K (000 Fig. 3) by the output scales below, about
# the nominal B0, K0 of configs/admittance.yaml: B = B0 + U damping, K = K0 + U stiffness (the paper's
# linear mapping; stated assumptions, calibrated against Tables 4-8). The scheduler then expresses
# these gains in the env's action coordinates (admittance.yaml's geometric map), which must contain
# B0 +- damping and K0 +- stiffness: checked when the scheduler is built.

# Membership functions (Fig. 4(b) shows seven Gaussian curves per variable, without numbers).
# Assumption: centres evenly spaced on [-1, 1] (NL = -1 ... PL = +1), and one width for all sets,
# sigma = (1/6) / sqrt(2 ln 2) = 0.141557, so that neighbouring sets cross at membership 0.5
# (full width at half maximum = the centre spacing 1/3). Symmetric sets keep Table 1's
# antisymmetry U(-E, -EC) = -U(E, EC).
e:
  centres: [-1.0, -0.6666666666666666, -0.3333333333333333, 0.0, 0.3333333333333333, 0.6666666666666666, 1.0]
  sigmas: [0.141557, 0.141557, 0.141557, 0.141557, 0.141557, 0.141557, 0.141557]
ec:
  centres: [-1.0, -0.6666666666666666, -0.3333333333333333, 0.0, 0.3333333333333333, 0.6666666666666666, 1.0]
  sigmas: [0.141557, 0.141557, 0.141557, 0.141557, 0.141557, 0.141557, 0.141557]
u:
  centres: [-1.0, -0.6666666666666666, -0.3333333333333333, 0.0, 0.3333333333333333, 0.6666666666666666, 1.0]
  sigmas: [0.141557, 0.141557, 0.141557, 0.141557, 0.141557, 0.141557, 0.141557]

# weighted_average: the paper's eq. (6), U = sum W_i B_i / sum W_i (the default, as in the paper).
# centroid: the textbook Mamdani centroid of the max-aggregated, min-clipped output sets.
defuzzification: weighted_average
# Points of the output universe for centroid (step 0.002; must not exceed the narrowest sigma).
centroid_resolution: 1001

# Scheduler input normalisation (controllers.baselines.FuzzyGainScheduler), per arm and axis.
# Assumption (the paper only says that f and its derivative are "normalized"): the rule base is
# applied to the force magnitude and its signed rate of change,
#   E  = |f| / force_n                      (0 = no force, 1 = PL)
#   EC = sign(f) * (df/dt) / dforce_n_per_s (> 0: the push grows, < 0: it is released)
# because the signed form of Table 1 would soften the robot for a push in +x and stiffen it for the
# same push in -x, which means nothing for a symmetric exercise. A steady or growing push then gives
# U < 0 (the robot yields: lower B and K), a release gives U > 0 (it stiffens back toward the
# reference), and no force gives U = 0 (nominal B0, K0).
# Ranges: assumed voluntary pushes of up to ~30 N on the master (unaffected arm) and ~20 N on the
# slave (affected arm), built up within a few tenths of a second (the 10 Hz loop of 000 sec. II.C).
input_ranges:
  master:
    force_n: 30.0
    dforce_n_per_s: 300.0
  slave:
    force_n: 20.0
    dforce_n_per_s: 200.0
# Output scales of delta B (N s/m) and delta K (N/m) at U = +-1.
output_scales:
  damping: 600.0
  stiffness: 1700.0

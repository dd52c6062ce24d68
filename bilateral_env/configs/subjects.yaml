# Subjects of paper 000 Table 3 (all male, healthy) and the 50th percentile male of paper 004 Table V.
# height m, weight kg, arm_length m (paper 000's "arm's length"; we take it as acromion to the end of
# the hand and split it in the proportions of 004 Table V: 0.304 : 0.275 : 0.191).
# Segment masses: 004 Table V fractions of a 78 kg body unless a subject gives explicit masses.
subjects:
  S1:  {height: 1.68, weight: 58.0, arm_length: 0.835}
  S2:  {height: 1.80, weight: 85.0, arm_length: 0.911}
  S3:  {height: 1.82, weight: 72.0, arm_length: 0.903}
  S4:  {height: 1.75, weight: 70.0, arm_length: 0.863}
  S5:  {height: 1.81, weight: 83.0, arm_length: 0.901}
  S6:  {height: 1.76, weight: 67.0, arm_length: 0.878}
  S7:  {height: 1.83, weight: 69.0, arm_length: 0.916}
  S8:  {height: 1.83, weight: 90.0, arm_length: 0.920}
  S9:  {height: 1.86, weight: 85.0, arm_length: 0.928}
  S10: {height: 1.72, weight: 60.0, arm_length: 0.847}
  # 004 Table V: upper arm 0.304 m / 2.1 kg, lower arm 0.275 m / 1.2 kg, hand 0.191 m / 0.4 kg.
  # Height and weight are those of a 50th percentile male (ANSUR-type figures), used only for
  # the shoulder width and the tests' mass scaling; the segments are exactly Table V.
  P50M: {height: 1.755, weight: 78.0, arm_length: 0.770,
         segment_masses: [2.1, 1.2, 0.4]}
# The benchmark's split (issue 5): agents train and references are searched on S1-S7; every evaluation
# (compare, benchmark, the probe's test) runs the held-out S8-S10.
split:
  training: [S1, S2, S3, S4, S5, S6, S7]
  held_out: [S8, S9, S10]
# Brunnstrom stages of the affected arm (000 Table 2): each registered id has a variant per stage, and
# patient.yaml a profile per stage.
stages: [5, 6, 7]

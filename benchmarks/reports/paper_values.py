"""Paper 000's reported results (Tables 4-8 and 10), transcribed as constants.

Every number is copied from the paper's text (Tables 4-8: per-subject rows S1-S10 and the reported
mean and +-SD; Table 10: Pearson's r). Units are mm. Column names are those of
:func:`bilateral_env.metrics.episode_metrics`, so a simulated row and a paper row line up key by key:

    master_rms_mm     RMS of the master error |DT - measured master|
    ms_rms_mm         RMS of the master-slave error
    deviation_rms_mm  RMS of the trajectory deviation |RT - measured master| ("D")
    *_max_mm          the same criteria's maximum absolute value

Checks that hold on this transcription (tests/test_metrics.py):
- the mean of the ten subject rows reproduces the reported Mean to rounding;
- the reported +-SD is the *population* SD (ddof = 0) of the rows, to rounding;
- Table 10 is Pearson's r of the *RMS* columns of Tables 6 and 7 (the paper does not say which index;
  the RMS columns reproduce every entry to rounding, the max columns do not).

Table 8's printed Mean row is split in the text ("Mean ... 0.72 0.87 0.81" with the last value lost);
the self-cooperative M-S means (0.98 RMS, 5.66 max) are taken from docs/reference.md's summary, which agrees
with the paper's prose ("the mean RMS values are less than 1.00 mm", "less than 5.66 mm").

One cell does not reproduce: the ten self-cooperative M-S RMS rows as printed average 1.004 mm, not the
reported 0.98 (their population SD, 0.420, does match the reported 0.42). No single mistyped row explains
both, so the rows and the reported mean are kept as printed and the cell is listed in
``KNOWN_INCONSISTENCIES``; a report should compare against the reported mean and may cite this note.
"""

from __future__ import annotations

from dataclasses import dataclass

SUBJECTS = tuple(f"S{i}" for i in range(1, 11))
# Paper 000 III.A tested ten *healthy* subjects in every protocol: Brunnstrom stage 7 (normal motor
# function, 000 Table 2) for both arms' profiles, not each protocol's clinical target stage. Only a
# simulation at this stage is compared with the paper's numbers.
PAPER_STAGE = 7

COLUMNS_WITH_DEVIATION = ("master_rms_mm", "ms_rms_mm", "deviation_rms_mm",
                          "master_max_mm", "ms_max_mm", "deviation_max_mm")
COLUMNS_SELF = ("master_rms_mm", "ms_rms_mm", "master_max_mm", "ms_max_mm")


@dataclass(frozen=True)
class PaperTable:
    """One protocol/exercise block of paper 000's results: per-subject rows, reported mean and SD."""

    source: str                                  # e.g. "000 Table 4"
    protocol: str                                # passive | active | self_mimic | self_cooperative
    exercise: str                                # flexion_extension | abduction_adduction | square
    columns: tuple[str, ...]
    rows: dict[str, tuple[float, ...]]           # subject id -> values in `columns` order
    mean: tuple[float, ...]                      # the paper's reported Mean row
    sd: tuple[float, ...]                        # the paper's reported +-SD row (population SD)

    def column(self, name: str) -> tuple[float, ...]:
        """The ten subjects' values of one column, S1..S10."""
        j = self.columns.index(name)
        return tuple(self.rows[s][j] for s in SUBJECTS)

    def reported_mean(self, name: str) -> float:
        return self.mean[self.columns.index(name)]

    def reported_sd(self, name: str) -> float:
        return self.sd[self.columns.index(name)]


# 000 Table 4: flexion/extension, bilateral-passive protocol.
TABLE_4 = PaperTable(
    source="000 Table 4", protocol="passive", exercise="flexion_extension",
    columns=COLUMNS_WITH_DEVIATION,
    rows={
        "S1": (0.36, 0.52, 1.27, 1.82, 2.25, 2.16),
        "S2": (0.38, 0.54, 1.33, 2.17, 2.25, 2.62),
        "S3": (0.34, 0.52, 0.99, 1.95, 2.51, 2.62),
        "S4": (0.39, 0.52, 1.22, 2.15, 2.63, 2.53),
        "S5": (0.41, 0.52, 1.11, 2.21, 2.24, 2.34),
        "S6": (0.35, 0.48, 1.14, 2.06, 2.25, 2.51),
        "S7": (0.28, 0.38, 0.88, 1.82, 2.00, 2.00),
        "S8": (0.36, 0.49, 1.24, 2.12, 2.15, 2.11),
        "S9": (0.33, 0.49, 1.02, 1.90, 2.42, 2.07),
        "S10": (0.32, 0.46, 0.97, 2.35, 2.35, 2.58),
    },
    mean=(0.35, 0.49, 1.12, 2.06, 2.31, 2.35),
    sd=(0.04, 0.04, 0.14, 0.17, 0.17, 0.23),
)

# 000 Table 5: adduction/abduction, bilateral-passive protocol.
TABLE_5 = PaperTable(
    source="000 Table 5", protocol="passive", exercise="abduction_adduction",
    columns=COLUMNS_WITH_DEVIATION,
    rows={
        "S1": (0.30, 0.59, 0.87, 1.32, 2.78, 2.12),
        "S2": (0.41, 0.60, 0.94, 3.26, 2.78, 2.97),
        "S3": (0.32, 0.60, 0.87, 2.97, 3.01, 2.69),
        "S4": (0.28, 0.74, 0.88, 1.17, 3.67, 2.10),
        "S5": (0.37, 0.55, 0.93, 3.04, 2.73, 2.82),
        "S6": (0.31, 0.60, 0.83, 1.41, 2.78, 2.20),
        "S7": (0.36, 0.74, 0.88, 2.85, 3.75, 2.75),
        "S8": (0.36, 0.65, 0.96, 1.95, 3.41, 2.44),
        "S9": (0.41, 0.60, 0.97, 3.84, 3.05, 3.03),
        "S10": (0.31, 0.60, 0.90, 1.86, 3.07, 2.17),
    },
    mean=(0.34, 0.63, 0.90, 2.37, 3.10, 2.53),
    sd=(0.04, 0.06, 0.04, 0.89, 0.36, 0.35),
)

# 000 Table 6: flexion/extension, bilateral-active protocol.
TABLE_6 = PaperTable(
    source="000 Table 6", protocol="active", exercise="flexion_extension",
    columns=COLUMNS_WITH_DEVIATION,
    rows={
        "S1": (1.46, 1.92, 10.97, 7.58, 10.04, 53.67),
        "S2": (1.30, 1.60, 10.33, 7.66, 8.77, 52.51),
        "S3": (1.26, 1.71, 10.65, 7.66, 9.73, 54.09),
        "S4": (0.74, 0.99, 8.49, 4.08, 5.33, 35.97),
        "S5": (0.21, 0.47, 7.30, 1.99, 2.60, 25.96),
        "S6": (1.69, 1.97, 11.94, 10.65, 11.95, 70.17),
        "S7": (0.70, 0.78, 8.35, 4.72, 4.91, 42.16),
        "S8": (0.38, 0.49, 6.38, 3.12, 2.80, 25.73),
        "S9": (0.89, 1.16, 8.19, 5.09, 7.15, 39.33),
        "S10": (0.36, 0.39, 6.82, 2.13, 3.69, 31.73),
    },
    mean=(0.90, 1.15, 8.94, 5.47, 6.70, 43.13),
    sd=(0.48, 0.58, 1.81, 2.69, 3.14, 13.58),
)

# 000 Table 7: adduction/abduction, bilateral-active protocol.
TABLE_7 = PaperTable(
    source="000 Table 7", protocol="active", exercise="abduction_adduction",
    columns=COLUMNS_WITH_DEVIATION,
    rows={
        "S1": (0.70, 0.74, 8.14, 3.68, 3.83, 36.14),
        "S2": (1.32, 1.27, 10.19, 7.45, 7.71, 54.14),
        "S3": (0.33, 0.33, 6.87, 1.90, 2.15, 24.85),
        "S4": (1.26, 1.60, 11.17, 9.24, 9.87, 62.23),
        "S5": (1.36, 1.22, 11.65, 7.03, 7.30, 52.77),
        "S6": (1.41, 1.40, 10.93, 8.01, 8.87, 56.53),
        "S7": (1.03, 1.04, 9.25, 7.25, 7.63, 52.76),
        "S8": (0.62, 0.63, 8.31, 3.54, 4.20, 33.67),
        "S9": (0.87, 1.07, 8.41, 5.35, 6.88, 40.64),
        "S10": (1.05, 1.24, 8.94, 7.66, 8.83, 55.52),
    },
    mean=(1.00, 1.05, 9.39, 6.11, 6.73, 46.93),
    sd=(0.34, 0.36, 1.47, 2.25, 2.38, 11.57),
)

# 000 Table 8, self-mimic columns (no reference trajectory, so no deviation D).
TABLE_8_SELF_MIMIC = PaperTable(
    source="000 Table 8 (self-mimic)", protocol="self_mimic", exercise="square",
    columns=COLUMNS_SELF,
    rows={
        "S1": (1.30, 1.51, 6.54, 7.21),
        "S2": (0.46, 0.50, 3.01, 3.36),
        "S3": (1.17, 1.38, 7.08, 7.99),
        "S4": (0.67, 0.75, 4.11, 4.52),
        "S5": (0.68, 0.86, 4.25, 4.72),
        "S6": (0.45, 0.62, 3.22, 3.82),
        "S7": (0.49, 0.61, 3.58, 3.85),
        "S8": (0.30, 0.37, 2.08, 2.96),
        "S9": (1.15, 1.59, 8.27, 9.33),
        "S10": (0.51, 0.55, 3.77, 4.03),
    },
    mean=(0.72, 0.87, 4.59, 5.18),
    sd=(0.34, 0.43, 1.90, 2.08),
)

# 000 Table 8, self-cooperative columns; M-S means 0.98 / 5.66 from docs/reference.md (see module docstring).
TABLE_8_SELF_COOPERATIVE = PaperTable(
    source="000 Table 8 (self-cooperative)", protocol="self_cooperative", exercise="square",
    columns=COLUMNS_SELF,
    rows={
        "S1": (1.33, 1.53, 7.16, 8.00),
        "S2": (1.15, 1.48, 7.88, 8.35),
        "S3": (0.35, 0.44, 2.37, 2.77),
        "S4": (0.81, 0.92, 4.70, 5.02),
        "S5": (1.29, 1.53, 8.15, 8.81),
        "S6": (1.03, 1.25, 6.36, 6.74),
        "S7": (0.36, 0.56, 2.97, 3.70),
        "S8": (1.04, 1.18, 6.45, 6.74),
        "S9": (0.40, 0.59, 2.98, 3.50),
        "S10": (0.33, 0.56, 2.48, 3.01),
    },
    mean=(0.81, 0.98, 5.15, 5.66),
    sd=(0.39, 0.42, 2.19, 2.22),
)

PAPER_TABLES: dict[tuple[str, str], PaperTable] = {
    (t.protocol, t.exercise): t
    for t in (TABLE_4, TABLE_5, TABLE_6, TABLE_7, TABLE_8_SELF_MIMIC, TABLE_8_SELF_COOPERATIVE)
}

# (table source, column) -> the mean of the printed subject rows, where it misses the reported mean by
# more than rounding. See the module docstring.
KNOWN_INCONSISTENCIES: dict[tuple[str, str], float] = {
    ("000 Table 8 (self-cooperative)", "ms_rms_mm"): 1.004,
}

# 000 Table 10: Pearson's r between the criteria in the active protocol, rows/columns in this order.
# The paper reports no p-values, only "the significance level is 0.05".
TABLE_10_CRITERIA = ("master_rms_mm", "ms_rms_mm", "deviation_rms_mm")
TABLE_10 = {
    "flexion_extension": ((1.00, 0.99, 0.97),
                          (0.99, 1.00, 0.97),
                          (0.97, 0.97, 1.00)),
    "abduction_adduction": ((1.00, 0.93, 0.94),
                            (0.93, 1.00, 0.87),
                            (0.94, 0.87, 1.00)),
}
# The active-protocol table whose subject rows Table 10 correlates, per exercise.
TABLE_10_SOURCE = {"flexion_extension": TABLE_6, "abduction_adduction": TABLE_7}

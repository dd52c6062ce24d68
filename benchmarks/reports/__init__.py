"""The reports: report (paper 000's tables and figures, ``report``), its plots and the paper's values;
training_report (002's training modes, ``training-modes``), swivel_report with swivel_predictors (002's
swivel-angle predictors, ``swivel-report``), ipam_report (004's Table IV cases, ``ipam-report``) and
patient_timeline (the v2 benchmark report's example episodes)."""

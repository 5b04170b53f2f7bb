"""Identifying the rig from the paper's reported results (`fufgym calibrate`).

paper: what the paper reports and how a crawl is measured against it; parameters: the rig's
unknowns with their plausible ranges and sources; evaluate: one candidate rig's crawl, cached;
calibrate: the stages (sensitivity, map, fit, verify). docs/calibration.md shows the result.
"""

STAGES = ("sensitivity", "map", "fit", "branch", "verify")

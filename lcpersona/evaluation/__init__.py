"""System-level evaluation: complete drives of the style presets through stochastic SUMO traffic on
a motorway route, every lane change extracted with its KPIs, summarised like the paper's table."""

from lcpersona.evaluation.drive import DriveConfig, DriveResult, drive
from lcpersona.evaluation.table import Evaluation, evaluate_table

__all__ = ["DriveConfig", "DriveResult", "Evaluation", "drive", "evaluate_table"]

"""A passenger's command in, a lane change out, through the library API.

python examples/command_to_lane_change.py "My baby is asleep in the back"
"""

from __future__ import annotations

import sys

from lcpersona import PAPER_TABLE
from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.sim.kpi import measure_kpis
from lcpersona.sim.simulation import simulate


def main() -> None:
    command = sys.argv[1] if len(sys.argv) > 1 else "I'm late for my flight"
    meaning = EmbeddedClassifier().classify(command)  # offline, no server
    params = PAPER_TABLE[(meaning.style, meaning.level)]
    report = measure_kpis(simulate(params))
    print(f"style={meaning.style} level={meaning.level} confidence={meaning.confidence:.2f}")
    print(f"valid={report.valid} lane_changes={len(report.events)} T_lc_mean={report.summary['T_lc_mean']:.2f} "
          f"max_abs_ay={report.summary['max_abs_ay']:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()

"""The envelope and payload studies: their reports on small grids, and the payload at which the loop goes
unstable against a second method (the eigenvalues of the hand-assembled loop)."""
import math

import numpy as np
import pytest

from controller_fmu import manipulator_design
from cosim.thesis.studies import envelope_study, loop_margin, payload_study, unstable_payload
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

STOP = 4.0


def _margin_by_hand(theta2, payload):
    """Largest real part of the eigenvalues of Compensator.closed_loop_system (no python-control)."""
    design = manipulator_design(theta2)
    A, _, _, _ = design.compensator.closed_loop_system(*linearize(0.0, theta2, TABLE_II_1.replace(payload=payload)))
    return float(np.max(np.linalg.eigvals(A).real))


@pytest.mark.parametrize("theta2_deg", [0.0, 90.0])
def test_the_unstable_payload_is_where_the_hand_assembled_loop_turns_unstable(theta2_deg):
    theta2 = math.radians(theta2_deg)
    mass = unstable_payload(theta2)
    assert mass is not None and 0.5 < mass < 20.0
    assert _margin_by_hand(theta2, 0.99 * mass) < 0.0 < _margin_by_hand(theta2, 1.01 * mass)
    assert loop_margin(theta2, 0.0) == pytest.approx(_margin_by_hand(theta2, 0.0), abs=1e-6)  # -0.5: |Q|'s root


def test_the_envelope_report(fmu_paths, tmp_path):
    # 10 s: the slowest of these cases (135 deg, 30 deg step) is within 1 deg of its command by then
    rows = envelope_study(tmp_path, fmu_paths["PlanarArm"].parent, theta2=(0.0, 135.0), steps=(10.0, 30.0),
                          workers=2, stop_time=10.0)
    assert len(rows) == 4 and all(row["stable"] == "Y" for row in rows)
    slip = {(row["theta2"], row["step1"]): row["slip"] for row in rows}
    assert slip[(0.0, 10.0)] == "N" and slip[(0.0, 30.0)] == "Y" and slip[(135.0, 30.0)] == "N"  # Table V.8
    report = (tmp_path / "envelope.md").read_text()
    assert "| 0 | 10.0 | 30.0 | - |" in report  # good up to 10 deg; slips from 30 deg
    for field in ("nl_po", "nl_st", "max_err", "slip"):
        assert (tmp_path / "figures" / f"envelope_{field}.png").stat().st_size > 1000


def test_the_payload_report(fmu_paths, tmp_path):
    rows = payload_study(tmp_path, fmu_paths["PlanarArm"].parent, payloads=(0.0, 3.0), theta2=(0.0,), workers=2,
                         stop_time=STOP)
    by_payload = {row["payload"]: row for row in rows}
    assert by_payload[0.0]["stable"] == "Y"
    assert by_payload[3.0]["stable"] == "N"  # beyond the 1.83 kg at which the linearised loop turns unstable
    report = (tmp_path / "payload.md").read_text()
    assert f"| 0 | {unstable_payload(0.0):.2f} |" in report  # the mass checked against the hand-built loop above

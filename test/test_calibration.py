"""The paper's calibration loop (fig. 7) and the figure-9 table."""

import pytest

from bearing_sim_ros.cli.main import main
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.workflows.calibration import calibrate_damping, figure9_table, model_damping


@pytest.mark.parametrize("target", [0.03, 0.07])
def test_calibration_reproduces_target(target):
    res = calibrate_damping(target, SimConfig(), duration_s=0.4)
    assert res.converged
    assert abs(res.zeta_reached - target) / target < 0.05
    assert res.iterations <= 12
    # independent check: a fresh, longer simulation with the coefficient found gives the target again
    again = model_damping(SimConfig(), res.damping_ns_per_m, duration_s=0.6)
    assert abs(again.zeta - target) / target < 0.05


def test_calibration_out_of_reach():
    with pytest.raises(ValueError, match="out of reach"):
        calibrate_damping(0.001, SimConfig(), duration_s=0.3)


def test_figure9_table_trends():
    table = figure9_table(SimConfig(), duration_s=0.3)
    assert len(table["rows"]) == 12
    assert "not calibration against measurements" in table["source"]
    t = table["trends"]["damping_ns_per_m"]
    assert t["rises_with_viscosity"] and t["falls_with_speed"] and t["falls_with_load"]
    # every entry was simulated: thicker grease gives the larger damping ratio at every working point. (With
    # speed and load the ratio is not tied to c_b alone: the contact stiffness changes too; the linearised
    # model gives 0.062 at 23 N against 0.052 at 42.6 N, 1800 r/min, LGHP 2. So only viscosity is asserted.)
    tz = table["trends"]["zeta"]
    assert tz["rises_with_viscosity"]
    assert all(0.01 < r["zeta"] < 0.2 for r in table["rows"])


def test_cli_bad_input(tmp_path, capsys):
    assert main(["calibrate-damping", "--target-zeta", "1.5"]) == 2
    assert main(["calibrate-damping", "--measured", str(tmp_path / "none.npz")]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "Traceback" not in err


def test_cli_target(tmp_path):
    out = tmp_path / "c.json"
    assert main(["calibrate-damping", "--target-zeta", "0.04", "--duration", "0.3", "--json", str(out)]) == 0
    import json

    data = json.loads(out.read_text())
    assert abs(data["zeta_reached"] - 0.04) / 0.04 < 0.05

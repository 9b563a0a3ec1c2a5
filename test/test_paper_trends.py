"""The paper's trends (figs 11-13, table 3) from the simulation, as `bearing-sim paper-figures` reports them.

Two of the paper's trends do NOT come out of our model (numbers at 1 s per working point):
* higher viscosity -> smaller fault-line amplitude: LGEV 2 gives 2-4 % *larger* BPFO lines than LGHP 2
  (e.g. 42.6 N / 1800 r/min: 0.0482 vs 0.0466 m/s^2);
* higher load -> smaller orbits: 42.6 N gives *larger* orbits than 23 N (outer ring x range 0.84 vs 0.27 um).
They are reported in trends.json as FAIL and kept here as strict expected failures: if a model change makes
them pass, the xfail turns into a failure and this note must be revisited.

The fault line read where condition monitoring reads it, in the squared envelope spectrum, does fall with
viscosity (42.6 N / 1800 r/min: LGHP 2 about 98, LGEV 2 about 62 (m/s^2)^2): that trend is tested as passing.
"""

import json

import pytest

from bearing_sim_ros.cli.main import main
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.workflows.paper_study import paper_trends

DISAGREES = pytest.mark.xfail(
    strict=True,
    reason="a known disagreement of our model with the paper (module docstring; README 'Known disagreements')",
)

PASSING = (
    "viscosity -> smaller inner orbit",
    "viscosity -> smaller outer orbit",
    "viscosity -> less load-zone force fluctuation",
    "speed -> larger BPFO amplitude",
    "speed -> larger x range of inner orbit",
    "speed -> larger x range of outer orbit",
    "load -> larger BPFO amplitude",
    "viscosity -> smaller envelope fault line",
    "load -> larger envelope fault line",
    "speed -> larger envelope fault line",
)
FAILING = (
    "viscosity -> smaller BPFO amplitude",
    "viscosity -> smaller harmonics",
    "load -> smaller inner orbit",
    "load -> smaller outer orbit",
)


@pytest.fixture(scope="module")
def report():
    return paper_trends(SimConfig(), duration_s=1.0)[1]


def _checks(report, prefix):
    found = [c for c in report["checks"] if c["check"].startswith(prefix)]
    assert found, prefix
    return found


@pytest.mark.parametrize("prefix", PASSING)
def test_trend_from_model(report, prefix):
    for c in _checks(report, prefix):
        assert c["pass"], (c["check"], c["values"])


@DISAGREES
@pytest.mark.parametrize("prefix", FAILING)
def test_trend_paper_only(report, prefix):
    for c in _checks(report, prefix):
        assert c["pass"], (c["check"], c["values"])


def test_report_is_honest(report):
    # Every check is one of the named trends, and the failures the summary counts are exactly the known
    # disagreements (FAILING, the strict xfails above): a new check, a new failure or a lost one fails here.
    names = [c["check"] for c in report["checks"]]
    unnamed = [n for n in names if not n.startswith(PASSING + FAILING)]
    assert not unnamed, unnamed
    failed = sorted(c["check"] for c in report["checks"] if not c["pass"])
    assert failed == sorted(n for n in names if n.startswith(FAILING))
    assert report["summary"] == {"passed": len(names) - len(failed), "failed": len(failed)}
    assert all("values" in c and "pass" in c for c in report["checks"])
    assert "not reproduced" in report["fig14"]


def test_cli_writes_figures(tmp_path):
    out = tmp_path / "figs"
    assert main(["paper-figures", "--out", str(out), "--duration", "0.3"]) == 0
    for name in (
        "fig10_contact_forces.png",
        "fig11_contact_force_greases.png",
        "fig12_spectra.png",
        "fig13_orbits.png",
        "trends.json",
    ):
        assert (out / name).stat().st_size > 1000
    data = json.loads((out / "trends.json").read_text())
    assert data["checks"]

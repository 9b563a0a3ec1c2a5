"""Issue 11: every bad input to ``bearing-sim`` is one line ``bearing-sim COMMAND: error: ...`` and exit 2,
found before any simulation, analysis or fit starts; outputs are never overwritten without ``--force``.

In-process calls of ``main([...])`` (capsys); the expensive work (simulation, fit, calibration) is replaced
by a function that records that it was reached, so "refused before the work" is asserted directly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.cli.main import main
from bearing_sim_ros.model.effects import EFFECTS

REPO = Path(__file__).resolve().parents[1]

#: a 309-byte YAML "billion laughs": 9**8 (43 million) strings once the aliases are expanded
ALIAS_BOMB = (
    "\n".join(
        ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
        + [f"{n}: &{n} [{','.join(['*' + p] * 9)}]" for p, n in zip("abcdef", "bcdefg", strict=False)]
        + ["load_n: [" + ",".join(["*g"] * 9) + "]"]
    )
    + "\n"
)


def one_line_error(capsys, rc: int, command: str, *fragments: str) -> str:
    """Assert exit 2 and exactly one stderr line ``bearing-sim COMMAND: error: ...`` holding ``fragments``."""
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"bearing-sim {command}: error: "), err
    for frag in fragments:
        assert frag in err, (frag, err)
    return err


class Reached(Exception):
    """Raised by the stand-in of the expensive step: the command got past its input checks."""


@pytest.fixture
def no_work(monkeypatch):
    """Replace simulation, fit, calibration and the paper figures by a stand-in that raises :class:`Reached`."""
    calls = []

    def stand_in(*args, **kwargs):
        calls.append(args)
        raise Reached

    import bearing_sim_ros.analysis.streaming as streaming
    import bearing_sim_ros.cli.paper_figures as paper_figures
    import bearing_sim_ros.cli.simulate as simulate
    import bearing_sim_ros.discrepancy.report as report
    import bearing_sim_ros.workflows.calibration as calibration

    monkeypatch.setattr(simulate, "simulate", stand_in)
    monkeypatch.setattr(report, "run_discrepancy", stand_in)
    monkeypatch.setattr(paper_figures, "paper_trends", stand_in)
    monkeypatch.setattr(calibration, "calibrate_damping", stand_in)
    monkeypatch.setattr(streaming, "analyze_window", stand_in)
    return calls


def _npz(path: Path, seconds: float = 1.2, fs: float = 20000.0, rpm: float = 1800.0) -> Path:
    x = np.random.default_rng(0).normal(size=int(seconds * fs))
    np.savez(
        path,
        t=np.arange(x.size) / fs,
        accel=x,
        sample_rate_hz=fs,
        metadata=json.dumps({"speed_rpm": rpm, "bearing": "6204"}),
    )
    return path


# ------------------------------------------------------------------------------ 1. YAML files from the user
BAD_YAML = {
    "malformed": ("load_n: [1, 2\nspeed_rpm: {\n", "not valid YAML", "line 2"),
    "tabs": ("defect:\n\twidth_mm: 0.3\n", "tabs", "line 2, column 1"),
    "binary": (bytes(range(256)) * 8, "binary file", "NUL byte"),
    "not utf-8": (b"load_n: \xff\xfe 3\n", "not UTF-8", "0xff"),
    "alias bomb": (ALIAS_BOMB, "alias", "10000 YAML nodes"),
    "recursive alias": ("a: &a [*a]\n", "recursive alias"),
    "a list": ("- load_n\n- 3\n", "expected a mapping", "a list"),
    "a scalar": ("just some text\n", "expected a mapping"),
    "unknown key": ("load_n: 20\nlaod_n: 3\n", "laod_n", "unknown parameter"),
    "bad value": ("load_n: [" + ", ".join(["123456789"] * 200) + "]\n", "load_n", "expected a number"),
}


def _write(path: Path, content) -> Path:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


@pytest.mark.parametrize("case", sorted(BAD_YAML))
def test_bad_config_file_is_one_short_line_before_any_simulation(tmp_path, capsys, no_work, case):
    content, *fragments = BAD_YAML[case]
    cfg = _write(tmp_path / "model.yaml", content)
    rc = main(["simulate", "--duration", "0.1", "--out", str(tmp_path / "x.npz"), "--config", str(cfg)])
    err = one_line_error(capsys, rc, "simulate", f"{cfg}: ", *fragments)
    assert len(err) < 400, len(err)  # echoed content is capped (the alias bomb was a 28 MB line)
    assert not no_work and not (tmp_path / "x.npz").exists()


def test_alias_bomb_fits_the_issue_size():
    assert len(ALIAS_BOMB.encode()) < 378


@pytest.mark.parametrize("case", ["alias bomb", "tabs", "binary", "a list", "unknown key"])
def test_bad_conditions_file_for_discrepancy(tmp_path, capsys, no_work, case):
    content, *fragments = BAD_YAML[case]
    cond = _write(tmp_path / "conditions.yaml", content)
    rc = main(
        [
            "discrepancy",
            "--measured",
            str(_npz(tmp_path / "m.npz")),
            "--conditions",
            str(cond),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = one_line_error(capsys, rc, "discrepancy", f"{cond}: ")
    assert len(err) < 400
    if case != "unknown key":  # the conditions file words this one its own way
        for frag in fragments:
            assert frag in err
    assert not no_work


@pytest.mark.parametrize("option", ["--baseline-config"])
def test_bad_baseline_config_for_discrepancy(tmp_path, capsys, no_work, option):
    cfg = _write(tmp_path / "base.yaml", ALIAS_BOMB)
    rc = main(
        ["discrepancy", "--measured", str(_npz(tmp_path / "m.npz")), option, str(cfg), "--out", str(tmp_path / "out")]
    )
    one_line_error(capsys, rc, "discrepancy", f"{cfg}: ", "alias")
    assert not no_work


@pytest.mark.parametrize(
    "content, fragment",
    [
        (ALIAS_BOMB, "alias"),
        ("n_balls: 9\nball_diameter_mm: 7.9\npitch_diameter_mm: 33.5\ncolour: red\n", "unknown geometry key 'colour'"),
        ("n_balls: nine\nball_diameter_mm: 7.9\npitch_diameter_mm: 33.5\n", "n_balls"),
        ("[9, 7.9, 33.5]\n", "expected a mapping"),
    ],
    ids=["alias bomb", "unknown key", "not a number", "a list"],
)
def test_bad_geometry_file_for_analyze(tmp_path, capsys, no_work, content, fragment):
    geom = _write(tmp_path / "geom.yaml", content)
    rc = main(["analyze", str(_npz(tmp_path / "m.npz")), "--geometry", str(geom)])
    one_line_error(capsys, rc, "analyze", f"{geom}: ", fragment)
    assert not no_work


def test_huge_yaml_file_is_refused_without_reading_it(tmp_path, capsys):
    from bearing_sim_ros.model.config import MAX_YAML_BYTES

    big = tmp_path / "big.yaml"
    with big.open("wb") as fh:  # sparse: only the size is large
        fh.truncate(MAX_YAML_BYTES + 1)
    rc = main(["frequencies", "--config", str(big)])
    one_line_error(capsys, rc, "frequencies", "too large", str(MAX_YAML_BYTES))


def test_valid_config_with_a_small_alias_still_works(tmp_path, capsys):
    cfg = _write(
        tmp_path / "ok2.yaml", "bearing: &b '6205'\nnode:\n  ros__parameters:\n    bearing: *b\n    speed_rpm: 1796\n"
    )
    assert main(["frequencies", "--config", str(cfg)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bearing"] == "6205" and out["speed_rpm"] == 1796.0


# ------------------------------------------------------------------------------ 2. the stability check
def _refused_for_stability(tmp_path, capsys, sets: list[str], *fragments: str) -> tuple[list[str], float]:
    """``bearing-sim simulate`` with ``--set`` each of ``sets``: one line, exit 2, naming ``fragments``, no output
    written. Returns the arguments and the allowed step (s) the message names."""
    args = ["simulate", "--duration", "0.1", "--out", str(tmp_path / "x.npz"), "--quiet"]
    for s in sets:
        args += ["--set", s]
    err = one_line_error(capsys, main(args), "simulate", "too large for stability", "allowed up to", *fragments)
    assert not (tmp_path / "x.npz").exists()
    return args, float(err.rsplit("allowed up to ", 1)[1].split()[0])


@pytest.mark.parametrize(
    "sets, fragments",
    [
        (["damping_ns_per_m=5000"], ["c_b = 5000 N s/m", "set by damping_ns_per_m", "lower damping_ns_per_m"]),
        (
            ["grease=LGEV2", "temperature_c=-10"],
            ["grease model", "LGEV2", "temperature_c = -10", "raise temperature_c"],
        ),
    ],
)
def test_in_range_values_that_fail_the_rk4_stability_check(tmp_path, capsys, sets, fragments):
    _, limit = _refused_for_stability(
        tmp_path, capsys, ["solver.scheme=rk4", *sets], "RK4 step in use, 5e-06 s", "solver.step_s", *fragments
    )
    assert limit < 5e-6  # the stable step it names is below the step in use


@pytest.mark.parametrize("mode", ["always", "contact"])
def test_damping_that_fails_the_exponential_stability_check_is_refused(tmp_path, capsys, mode):
    """krogstad_rk4 at c_b = 5000 N s/m: refused before the run (it diverged at 10 us when only the linearised
    ball bounded the step), naming the cause, and the step it names does run."""
    args, limit = _refused_for_stability(
        tmp_path,
        capsys,
        ["solver.scheme=krogstad_rk4", "damping_ns_per_m=5000", f"solver.damping_mode={mode}"],
        "krogstad_rk4 step in use, 1e-05 s",
        "solver.exp_step_s",
        "c_b = 5000 N s/m",
        "lower damping_ns_per_m",
    )
    assert limit < 1e-5
    ok = ["--set", f"solver.exp_step_s={limit:.6g}", "--force"]
    assert main(args + ok) == 0, capsys.readouterr().err
    assert (tmp_path / "x.npz").exists()


# ------------------------------------------------------------------------------ 3. outputs, checked first
@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "somefile.txt"
    path.write_text("not a directory\n")
    return path


@pytest.mark.parametrize(
    "extra, fragments",
    [
        (["--out", "/proc/x.npz"], ["--out /proc/x.npz", "cannot write in /proc"]),
        (["--out", "{file}/x.npz"], ["somefile.txt is a file, not a directory"]),
        (["--out", "{tmp}/x.npz", "--plot", "{file}/p.png"], ["--plot", "somefile.txt is a file, not a directory"]),
        (["--out", "{tmp}/x.npz", "--plot", "{tmp}/p.xyz"], ["--plot", "unknown output format '.xyz'", ".png"]),
        (["--out", "{tmp}/x.mcap", "--samples-per-message", "1"], ["--samples-per-message", "[2, 1000000]"]),
        (["--out", "{tmp}/x.npz", "--samples-per-message", "100"], ["--samples-per-message applies to .mcap"]),
        (["--out", "{tmp}/x.txt"], ["unknown format '.txt'"]),
        (["--out", "{tmp}/.npz"], ["needs a file name"]),
        (["--out", "{tmp}"], ["exists", "--force"]),
    ],
)
def test_simulate_output_problems_are_found_before_simulating(tmp_path, a_file, capsys, no_work, extra, fragments):
    extra = [e.format(file=a_file, tmp=tmp_path) for e in extra]
    rc = main(["simulate", "--duration", "0.1", "--quiet", *extra])
    one_line_error(capsys, rc, "simulate", *fragments)
    assert not no_work


@pytest.mark.parametrize(
    "command, option, args",
    [
        ("simulate", "--out", ["--duration", "0.1"]),
        ("simulate", "--plot", ["--duration", "0.1", "--out", "{tmp}/x.npz"]),
        ("discrepancy", "--out", ["--measured", "{tmp}/m.npz"]),
        ("paper-figures", "--out", []),
        ("analyze", "--json", ["{tmp}/m.npz"]),
    ],
)
@pytest.mark.parametrize(
    "bad, fragment",
    [("a\0b.npz", "NUL byte"), ("x" * 5000 + ".png", "invalid path")],
    ids=["nul byte", "name too long"],
)
def test_invalid_output_paths_are_one_line(tmp_path, capsys, no_work, command, option, args, bad, fragment):
    _npz(tmp_path / "m.npz")
    name = str(tmp_path / bad)
    if option in ("--out", "--plot") and command == "simulate":
        name = name.replace(".png", ".npz") if option == "--out" else name
    if option == "--json":
        name = name.replace(".png", ".json").replace(".npz", ".json")
    rc = main([command, *[a.format(tmp=tmp_path) for a in args], option, name])
    err = one_line_error(capsys, rc, command, option, fragment)
    assert len(err) < 500
    assert not no_work


def test_simulate_never_overwrites_without_force(tmp_path, capsys):
    out = tmp_path / "x.npz"
    out.write_bytes(b"precious")
    rc = main(["simulate", "--duration", "0.05", "--out", str(out), "--quiet"])
    one_line_error(capsys, rc, "simulate", str(out), "exists", "--force")
    assert out.read_bytes() == b"precious"
    assert main(["simulate", "--duration", "0.05", "--out", str(out), "--quiet", "--force"]) == 0
    assert np.load(out)["accel"].shape == (1000,)


def test_simulate_bag_directory_force_replaces_only_a_bag(tmp_path, capsys):
    bag = tmp_path / "bag"
    assert main(["simulate", "--duration", "0.05", "--out", str(bag), "--quiet"]) == 0
    assert (bag / "metadata.yaml").is_file()
    capsys.readouterr()
    one_line_error(
        capsys, main(["simulate", "--duration", "0.05", "--out", str(bag), "--quiet"]), "simulate", "exists", "--force"
    )
    assert main(["simulate", "--duration", "0.05", "--out", str(bag), "--quiet", "--force"]) == 0
    capsys.readouterr()
    (bag / "notes.txt").write_text("mine")  # no longer only a bag: refused even with --force
    rc = main(["simulate", "--duration", "0.05", "--out", str(bag), "--quiet", "--force"])
    one_line_error(capsys, rc, "simulate", "other than a bag's")
    assert (bag / "notes.txt").read_text() == "mine"


def test_simulate_plot_parent_is_created(tmp_path, capsys):
    png = tmp_path / "new" / "dir" / "p.png"
    assert (
        main(["simulate", "--duration", "0.05", "--out", str(tmp_path / "x.csv"), "--plot", str(png), "--quiet"]) == 0
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_discrepancy_out_under_a_file_is_refused_before_the_fit(tmp_path, a_file, capsys, no_work):
    rc = main(["discrepancy", "--measured", str(_npz(tmp_path / "m.npz")), "--out", f"{a_file}/out"])
    one_line_error(capsys, rc, "discrepancy", "somefile.txt is a file, not a directory")
    assert not no_work


def test_discrepancy_existing_report_needs_force(tmp_path, capsys, no_work):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("{}")
    m = str(_npz(tmp_path / "m.npz"))
    one_line_error(
        capsys,
        main(["discrepancy", "--measured", m, "--out", str(out)]),
        "discrepancy",
        "report.json",
        "exists",
        "--force",
    )
    assert not no_work and (out / "report.json").read_text() == "{}"
    with pytest.raises(Reached):  # with --force the checks pass and the fit starts
        main(["discrepancy", "--measured", m, "--out", str(out), "--force", "--quiet"])
    assert len(no_work) == 1


def test_discrepancy_missing_holdout_is_found_before_the_fit(tmp_path, capsys, no_work):
    rc = main(
        [
            "discrepancy",
            "--measured",
            str(_npz(tmp_path / "m.npz")),
            "--holdout",
            str(tmp_path / "no.npz"),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    one_line_error(capsys, rc, "discrepancy", "no.npz", "no such file")
    assert not no_work


def test_paper_figures_existing_output_needs_force(tmp_path, capsys, no_work):
    (tmp_path / "trends.json").write_text("{}")
    one_line_error(capsys, main(["paper-figures", "--out", str(tmp_path)]), "paper-figures", "trends.json", "--force")
    assert not no_work
    with pytest.raises(Reached):
        main(["paper-figures", "--out", str(tmp_path), "--force"])


def test_calibrate_damping_json_checked_before_calibrating(tmp_path, a_file, capsys, no_work):
    rc = main(["calibrate-damping", "--target-zeta", "0.03", "--json", f"{a_file}/r.json"])
    one_line_error(capsys, rc, "calibrate-damping", "--json", "is a file, not a directory")
    existing = tmp_path / "r.json"
    existing.write_text("{}")
    rc = main(["calibrate-damping", "--target-zeta", "0.03", "--json", str(existing)])
    one_line_error(capsys, rc, "calibrate-damping", "exists", "--force")
    assert not no_work


@pytest.mark.parametrize(
    "extra, fragments",
    [
        (["--json", "{file}/r.json"], ["--json", "is a file, not a directory"]),
        (["--json", "{tmp}/r.txt"], ["--json", "unknown output format"]),
        (["--plot", "{tmp}/p.nope"], ["--plot", "unknown output format"]),
        (["--json", "{tmp}/old.json"], ["old.json", "exists", "--force"]),
    ],
)
def test_analyze_outputs_checked_before_analysing(tmp_path, a_file, capsys, no_work, extra, fragments):
    (tmp_path / "old.json").write_text("{}")
    extra = [e.format(file=a_file, tmp=tmp_path) for e in extra]
    rc = main(["analyze", str(_npz(tmp_path / "m.npz")), *extra])
    one_line_error(capsys, rc, "analyze", *fragments)
    assert not no_work and (tmp_path / "old.json").read_text() == "{}"


# ------------------------------------------------------------------------------ 4. nonsense numbers
def test_analyze_refuses_fault_frequencies_above_nyquist(tmp_path, capsys, no_work):
    rc = main(["analyze", str(_npz(tmp_path / "m.npz")), "--rpm", "1e308"])
    one_line_error(capsys, rc, "analyze", "BPFO", "above the Nyquist frequency 10000 Hz", "1e+308 r/min")
    # also when the speed comes from the file
    rc = main(["analyze", str(_npz(tmp_path / "fast.npz", rpm=1e7))])
    one_line_error(capsys, rc, "analyze", "above the Nyquist frequency")
    assert not no_work


def test_analyze_below_nyquist_reaches_the_analysis(tmp_path, no_work):
    with pytest.raises(Reached):
        main(["analyze", str(_npz(tmp_path / "m.npz")), "--rpm", "1800"])


@pytest.mark.parametrize(
    "command, args, option, allowed",
    [
        ("discrepancy", ["--measured", "m.npz", "--out", "o", "--duration", "-1"], "--duration", "(0, 3600] s"),
        ("discrepancy", ["--measured", "m.npz", "--out", "o", "--duration", "0"], "--duration", "(0, 3600] s"),
        (
            "discrepancy",
            ["--measured", "m.npz", "--out", "o", "--max-effects", "-1"],
            "--max-effects",
            f"[1, {len(EFFECTS)}]",
        ),
        (
            "discrepancy",
            ["--measured", "m.npz", "--out", "o", "--max-effects", "0"],
            "--max-effects",
            f"[1, {len(EFFECTS)}]",
        ),
        ("discrepancy", ["--measured", "m.npz", "--out", "o", "--rpm", "-1800"], "--rpm", "(0, inf) r/min"),
        ("discrepancy", ["--measured", "m.npz", "--out", "o", "--fs", "nan"], "--fs", "not a finite number"),
        ("discrepancy", ["--measured", "m.npz", "--out", "o", "--load", "-3"], "--load", "[0, 5000] N"),
        ("simulate", ["--out", "x.npz", "--duration", "-1"], "--duration", "(0, 3600] s"),
        ("simulate", ["--out", "x.npz", "--duration", "1e400"], "--duration", "not a finite number"),
        (
            "simulate",
            ["--out", "x.mcap", "--duration", "1", "--samples-per-message", "0"],
            "--samples-per-message",
            "[2, 1000000]",
        ),
        ("analyze", ["m.npz", "--rpm", "0"], "--rpm", "(0, inf) r/min"),
        ("analyze", ["m.npz", "--fs", "-12000"], "--fs", "(0, 1e+07] Hz"),
        ("analyze", ["m.npz", "--harmonics", "0"], "--harmonics", "[1, 20]"),
        ("analyze", ["m.npz", "--band", "-5", "100"], "--band", "[0, 1e+07] Hz"),
        ("calibrate-damping", ["--target-zeta", "-0.1"], "--target-zeta", "(0, 1]"),
        ("calibrate-damping", ["--target-zeta", "0.03", "--duration", "0"], "--duration", "(0, 60] s"),
        ("calibrate-damping", ["--target-zeta", "0.03", "--rtol", "-1"], "--rtol", "(0, 0.5]"),
        ("calibrate-damping", ["--measured", "m.npz", "--rpm", "-1"], "--rpm", "(0, inf) r/min"),
        ("paper-figures", ["--out", "o", "--duration", "-1"], "--duration", "[0.2, 20] s"),
        ("frequencies", ["--set", "speed_rpm=-5"], "speed_rpm", "(0, 20000] r/min"),
        ("frequencies", ["--set", "seed=-1"], "seed", "[0, 2.14748e+09]"),
    ],
)
def test_numeric_options_say_the_allowed_range(capsys, no_work, command, args, option, allowed):
    rc = main([command, *args])
    one_line_error(capsys, rc, command, option, allowed)
    assert not no_work


def test_analyze_band_order(tmp_path, capsys, no_work):
    rc = main(["analyze", str(_npz(tmp_path / "m.npz")), "--band", "5000", "100"])
    one_line_error(capsys, rc, "analyze", "--band 5000 100", "LOW must be below HIGH")
    assert not no_work


# ------------------------------------------------------------------------------ 5. hostile inputs elsewhere
@pytest.mark.parametrize(
    "command, args, fragments",
    [
        (
            "simulate",
            ["--duration", "0.1", "--out", "{tmp}/x.npz", "--set", "laod_n=3"],
            ["laod_n: unknown parameter", "did you mean load_n"],
        ),
        (
            "simulate",
            ["--duration", "0.1", "--out", "{tmp}/x.npz", "--set", "load_n=heavy"],
            ["load_n", "expected a number in N", "'heavy'"],
        ),
        ("simulate", ["--duration", "0.1", "--out", "{tmp}/x.npz", "--set", "seed=1.5"], ["seed", "integer"]),
        (
            "simulate",
            ["--duration", "0.1", "--out", "{tmp}/x.npz", "--set", "defect.enabled=maybe"],
            ["defect.enabled", "not a boolean"],
        ),
        ("simulate", ["--duration", "0.1", "--out", "{tmp}/x.npz", "--set", "load_n"], ["expected key=value"]),
        ("simulate", ["--duration", "0.1", "--out", "{tmp}/x.npz", "--set", "=3"], ["empty parameter name"]),
        (
            "simulate",
            ["--duration", "0.1", "--out", "{tmp}/x.npz", "--set", "load_n=" + "9" * 5000],
            ["characters long"],
        ),
        ("simulate", ["--duration", "0.1", "--out", "{tmp}/x.npz", "--config", "{tmp}"], ["is a directory"]),
        ("simulate", ["--duration", "0.1", "--out", "{tmp}/x.npz", "--config", "{tmp}/none.yaml"], ["no such file"]),
        ("analyze", ["{tmp}"], ["is a directory"]),
        ("analyze", ["{tmp}/none.npz"], ["no such file"]),
        ("discrepancy", ["--measured", "{tmp}/none.npz", "--out", "{tmp}/o"], ["no such file"]),
        ("discrepancy", ["--measured", "{tmp}", "--out", "{tmp}/o"], ["is a directory"]),
        ("discrepancy", ["--measured", "{tmp}/m.npz", "--out", "{tmp}/o", "--set", "nonsense=1"], ["nonsense"]),
        ("calibrate-damping", ["--measured", "{tmp}/none.npz"], ["no such file"]),
        ("calibrate-damping", ["--measured", "{tmp}"], ["is a directory"]),
        ("frequencies", ["--set", "bearing=9999"], ["bearing", "allowed: 6203, 6204, 6205, mfpt"]),
    ],
)
def test_hostile_input_is_one_line(tmp_path, capsys, no_work, command, args, fragments):
    _npz(tmp_path / "m.npz")
    rc = main([command, *[a.format(tmp=tmp_path) for a in args]])
    err = one_line_error(capsys, rc, command, *fragments)
    assert len(err) < 500
    assert not no_work


def _bad_recording(tmp_path: Path, kind: str) -> Path:
    if kind == "empty csv":  # numpy warns on it (two more lines on stderr before)
        path = tmp_path / "empty.csv"
        path.write_text("")
    elif kind == "text samples":  # a ValueError of the reader, a traceback before
        path = tmp_path / "text.npz"
        np.savez(path, accel=np.array(["a"] * 30000), sample_rate_hz=20000.0)
    else:  # a negative speed in the file
        path = tmp_path / "negative.npz"
        np.savez(
            path,
            accel=np.random.default_rng(0).normal(size=30000),
            sample_rate_hz=20000.0,
            metadata=json.dumps({"speed_rpm": -1800.0, "bearing": "6204"}),
        )
    return path


@pytest.mark.parametrize(
    "kind, fragment",
    [
        ("empty csv", "empty"),
        ("text samples", "cannot read"),
        ("negative speed", "-1800 r/min, is not a positive number"),
    ],
)
@pytest.mark.parametrize("command", ["analyze", "discrepancy", "calibrate-damping"])
def test_unusable_recording_is_one_line_naming_the_file(tmp_path, capsys, no_work, command, kind, fragment):
    path = _bad_recording(tmp_path, kind)
    args = {
        "analyze": ["analyze", str(path)],
        "discrepancy": ["discrepancy", "--measured", str(path), "--out", str(tmp_path / "o")],
        "calibrate-damping": ["calibrate-damping", "--measured", str(path)],
    }[command]
    one_line_error(capsys, main(args), command, f"{path}: ", fragment)
    assert not no_work


def test_usage_errors_are_one_line(capsys):
    one_line_error(capsys, main(["simulate", "--out", "x.npz"]), "simulate", "--duration", "required")
    err = capsys.readouterr().err
    assert main(["no-such-command"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("bearing-sim: error: ") and "invalid choice" in err


def test_a_missing_subcommand_module_is_an_error(monkeypatch, capsys):
    import bearing_sim_ros.cli.main as cli_main

    monkeypatch.setattr(cli_main, "SUBCOMMANDS", cli_main.SUBCOMMANDS + ("no_such_module",))
    rc = cli_main.main(["params"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1
    assert "no_such_module" in err and "missing" in err


# ------------------------------------------------------------------------------ the real console script
def test_console_script_alias_bomb_one_line_exit_2(tmp_path):
    script = Path(sys.executable).with_name("bearing-sim")
    if not script.exists():
        pytest.skip("bearing-sim console script not installed in this environment")
    cfg = _write(tmp_path / "bomb.yaml", ALIAS_BOMB)
    proc = subprocess.run(
        [str(script), "simulate", "--duration", "1", "--out", str(tmp_path / "x.npz"), "--config", str(cfg)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"bearing-sim simulate: error: {cfg}: "), proc.stderr
    assert "alias" in lines[0] and len(lines[0]) < 400
    assert not (tmp_path / "x.npz").exists()


def test_console_script_usage_error_one_line_exit_2(tmp_path):
    script = Path(sys.executable).with_name("bearing-sim")
    if not script.exists():
        pytest.skip("bearing-sim console script not installed in this environment")
    proc = subprocess.run(
        [str(script), "discrepancy", "--measured", "m.npz", "--out", str(tmp_path), "--max-effects", "-1"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "--max-effects" in proc.stderr and f"[1, {len(EFFECTS)}]" in proc.stderr

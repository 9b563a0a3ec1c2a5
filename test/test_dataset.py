"""bearing-sim dataset: the design, the shards and the manifest, independence of the worker count, resuming
after a SIGKILL, and the spec's one-line errors (tiny records: 0.05 s each)."""

from __future__ import annotations

import fcntl
import itertools
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from bearing_sim_ros.batch.executor import make_executor
from bearing_sim_ros.model.config import ConfigError, param_specs
from bearing_sim_ros.workflows.dataset import (
    DatasetError,
    DatasetSpecError,
    build_dataset,
    defect_kinds,
    load_spec,
    read_manifest,
    record_seed,
    shard_name,
)

ROOT = Path(__file__).resolve().parents[1]

TINY = """\
name: tiny
seed: 11
records_per_shard: 2
record: {duration_s: 0.05, sample_rate_hz: 20000}
base: {noise_stddev: 0.2}
design:
  kind: grid
  parameters:
    fault: [none, outer_race]
    load_n: [23.0, 42.6]
    effects.slip.enabled: [false, true]
"""


def write(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bearing_sim_ros.cli.main", "dataset", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )


def shard_contents(out: Path) -> dict[str, dict[str, np.ndarray]]:
    """Every shard's datasets (signals, record, label, params/...) as arrays."""
    content: dict[str, dict[str, np.ndarray]] = {}
    for path in sorted((out / "shards").glob("*")):
        with h5py.File(path, "r") as f:
            items: dict[str, np.ndarray] = {}
            f.visititems(
                lambda name, obj, items=items: (
                    items.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None
                )
            )
        content[path.name] = items
    return content


# ------------------------------------------------------------------------------------------ the design
def test_grid_is_the_cartesian_product_with_per_record_seeds(tmp_path):
    spec = load_spec(write(tmp_path, TINY))
    combos = list(itertools.product(["none", "outer_race"], [23.0, 42.6], [False, True]))
    assert len(spec.records) == len(combos) == 8 and spec.n_shards == 4
    got = [(r.design["fault"], r.params["load_n"], r.params["effects.slip.enabled"]) for r in spec.records]
    assert sorted(got, key=str) == sorted(combos, key=str)
    for r in spec.records:
        assert r.seed == r.params["seed"] == record_seed(11, r.index)
        assert r.params["defect.enabled"] == (r.design["fault"] == "outer_race")
        assert r.label == r.design["fault"]
        assert r.effects == ("slip" if r.params["effects.slip.enabled"] else "none")
        assert r.params["noise_stddev"] == 0.2 and r.params["sample_rate_hz"] == 20000.0
    assert len({r.seed for r in spec.records}) == 8


def test_every_defect_kind_of_the_schema_is_a_fault_choice(tmp_path):
    """Kinds come from the schema's defect[.<kind>].enabled flags; choosing one enables it alone."""
    kinds = defect_kinds()
    flags = sorted(n for n in param_specs() if n.startswith("defect.") and n.endswith("enabled"))
    assert sorted(prefix + "enabled" for prefix in kinds.values()) == flags
    text = TINY.replace("fault: [none, outer_race]", f"fault: [none, {', '.join(kinds)}]")
    text = text.replace("    effects.slip.enabled: [false, true]\n", "    fault.width_mm: [0.15]\n")
    spec = load_spec(write(tmp_path, text))
    for r in spec.records:
        on = [f for f in flags if r.params[f]]
        assert on == ([] if r.label == "none" else [kinds[r.label] + "enabled"])
        if r.label != "none":
            assert r.params[kinds[r.label] + "width_mm"] == 0.15 == r.fault_width_mm
    assert {r.label for r in spec.records} == {"none", *kinds}


@pytest.mark.parametrize("kind", ["random", "lhs"])
def test_random_designs_are_seeded_and_in_range(tmp_path, kind):
    text = f"""\
    seed: 5
    record: {{duration_s: 0.05}}
    design:
      kind: {kind}
      records: 20
      parameters:
        load_n: {{uniform: [20.0, 60.0]}}
        speed_rpm: {{log_uniform: [900.0, 2700.0]}}
        grease: {{choice: [LGHP2, LGEV2]}}
        effects.waviness.order: {{uniform: [2, 30]}}
    """
    a = load_spec(write(tmp_path, text, "a.yaml"))
    b = load_spec(write(tmp_path, text, "b.yaml"))
    c = load_spec(write(tmp_path, text.replace("seed: 5", "seed: 6"), "c.yaml"))
    assert [r.params for r in a.records] == [r.params for r in b.records]
    assert [r.params["load_n"] for r in a.records] != [r.params["load_n"] for r in c.records]
    load = np.array([r.params["load_n"] for r in a.records])
    speed = np.array([r.params["speed_rpm"] for r in a.records])
    assert np.all((load >= 20) & (load <= 60)) and np.all((speed >= 900) & (speed <= 2700))
    assert {r.params["grease"] for r in a.records} == {"LGHP2", "LGEV2"}
    assert all(isinstance(r.params["effects.waviness.order"], int) for r in a.records)
    if kind == "lhs":  # one point in each of the 20 strata of every variable
        assert sorted(np.floor((load - 20) / 40 * 20).astype(int)) == list(range(20))
        log_u = np.log(speed / 900) / np.log(3)
        assert sorted(np.floor(log_u * 20).astype(int)) == list(range(20))


# ------------------------------------------------------------------------------------------ shards and manifest
@pytest.fixture(scope="module")
def serial_dataset(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    spec = load_spec(write(tmp, TINY.replace("records_per_shard: 2", "records_per_shard: 3")))
    with make_executor(1) as ex:
        result = build_dataset(spec, tmp / "out", executor=ex, progress=False, log=None)
    return spec, tmp / "out", result


def test_manifest_matches_shards(serial_dataset):
    spec, out, result = serial_dataset
    assert result.records_simulated == 8 and result.shards_written == 3  # 3 + 3 + 2 records
    rows = read_manifest(out)
    assert [r["record"] for r in rows] == list(range(8))  # every record once
    seen = []
    for row, rec in zip(rows, spec.records, strict=True):
        assert {n: row[n] for n in param_specs()} == rec.params  # every parameter as designed
        assert (row["label"], row["fault_width_mm"], row["effects"]) == (rec.label, rec.fault_width_mm, rec.effects)
        with h5py.File(out / row["shard"], "r") as f:
            assert f["record"][row["row"]] == rec.index
            assert f["label"][row["row"]].decode() == rec.label
            assert f["params/load_n"][row["row"]] == rec.params["load_n"]
            assert bool(f["params/defect.enabled"][row["row"]]) == rec.params["defect.enabled"]
            sig = f["signals"][row["row"]]
            assert sig.dtype == np.float32 and sig.shape == (spec.n_samples,) == (1000,)
            assert np.all(np.isfinite(sig)) and np.std(sig) > 0
            assert row["rms_m_s2"] == pytest.approx(float(np.sqrt(np.mean(sig.astype(float) ** 2))), rel=1e-6)
        seen.append((row["shard"], row["row"]))
    assert len(set(seen)) == 8
    assert sorted(p.name for p in (out / "shards").iterdir()) == [Path(shard_name(k)).name for k in range(3)]
    import json

    meta = json.loads((out / "dataset.json").read_text())
    assert meta["complete"] is True and meta["n_records"] == 8 and meta["spec_hash"] == spec.spec_hash


def test_results_do_not_depend_on_the_worker_count(serial_dataset, tmp_path):
    spec, out1, _ = serial_dataset
    with make_executor(2) as ex:
        assert ex.n_workers == 2
        build_dataset(spec, tmp_path / "out2", executor=ex, progress=False, log=None)
    a, b = shard_contents(out1), shard_contents(tmp_path / "out2")
    assert a.keys() == b.keys()
    for shard in a:
        assert a[shard].keys() == b[shard].keys()
        for name in a[shard]:
            np.testing.assert_array_equal(a[shard][name], b[shard][name], err_msg=f"{shard}:{name}")
    assert (out1 / "manifest.csv").read_text() == (tmp_path / "out2" / "manifest.csv").read_text()


def test_complete_directory_is_left_alone_and_other_spec_refused(serial_dataset, tmp_path):
    spec, out, _ = serial_dataset
    with make_executor(1) as ex:
        again = build_dataset(spec, out, executor=ex, progress=False, log=None)
    assert again.records_simulated == 0 and again.shards_kept == 3
    other = write(tmp_path, TINY.replace("seed: 11", "seed: 12"))
    r = cli(str(other), "--out", str(out), "--quiet")
    assert r.returncode == 2 and "different spec" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("x")
    r = cli(str(other), "--out", str(tmp_path / "junk"), "--quiet")
    assert r.returncode == 2 and "not a dataset directory" in r.stderr


def test_missing_shard_recomputed_stale_part_removed(serial_dataset, tmp_path):
    spec, out, _ = serial_dataset
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / shard_name(1)).unlink()
    (copy / "manifest.csv").unlink()
    stale = copy / "shards" / ".shard-00001.h5.part"
    stale.write_bytes(b"half a shard")
    messages: list[str] = []
    with make_executor(1) as ex:
        result = build_dataset(spec, copy, executor=ex, progress=True, log=messages.append)
    assert (result.shards_kept, result.shards_written, result.records_simulated) == (2, 1, 3)
    assert any("2 of 3 shards already complete" in m for m in messages)
    assert not stale.exists()
    assert (copy / "manifest.csv").read_text() == (out / "manifest.csv").read_text()
    a, b = shard_contents(out), shard_contents(copy)
    for name in a["shard-00001.h5"]:
        np.testing.assert_array_equal(a["shard-00001.h5"][name], b["shard-00001.h5"][name], err_msg=name)


def test_progress_bar_counts_records(serial_dataset, tmp_path, capsys):
    spec, _, _ = serial_dataset
    with make_executor(1) as ex:
        build_dataset(spec, tmp_path / "p", executor=ex, progress=True, log=None)
    err = capsys.readouterr().err
    assert "dataset" in err and "8/8" in err


def test_one_writer_per_directory(serial_dataset, tmp_path):
    spec, _, _ = serial_dataset
    (tmp_path / "locked").mkdir()
    with open(tmp_path / "locked" / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with make_executor(1) as ex, pytest.raises(DatasetError, match="another bearing-sim dataset is writing"):
            build_dataset(spec, tmp_path / "locked", executor=ex, progress=False, log=None)
    assert not list((tmp_path / "locked" / "shards").glob("*.h5"))


@pytest.mark.parametrize("name", ["example.yaml", "random.yaml"])
def test_shipped_specs_are_valid(name):
    spec = load_spec(ROOT / "config" / "datasets" / name)
    assert len(spec.records) == 64 and {"none", "outer_race"} <= {r.label for r in spec.records}


# ------------------------------------------------------------------------------------------ resume after SIGKILL
def test_resumes_after_being_killed(tmp_path):
    text = TINY.replace("records_per_shard: 2", "records_per_shard: 1").replace("duration_s: 0.05", "duration_s: 0.1")
    spec_path = write(tmp_path, text)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "bearing_sim_ros.cli.main", "dataset", str(spec_path), "--out", str(out)]
    proc = subprocess.Popen([*cmd, "--workers", "1", "--quiet"], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    first = out / shard_name(0)
    deadline = time.monotonic() + 240
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read()
    proc.stderr.close()
    assert first.exists() and not (out / "manifest.csv").exists()
    spec = load_spec(spec_path)
    finished = sorted((out / "shards").glob("shard-*.h5"))
    assert 1 <= len(finished) < spec.n_shards
    for path in finished:  # a final name is only ever a complete shard
        with h5py.File(path, "r") as f:
            assert f["signals"].shape == (1, spec.n_samples) and np.all(np.isfinite(f["signals"][()]))
    kept = {p.name: p.stat().st_mtime_ns for p in finished}

    r = subprocess.run([*cmd, "--workers", "1", "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} of {spec.n_shards} shards already complete" in r.stdout
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("shards/shard-*.h5") if p.name in kept} == kept
    assert sorted(p.name for p in (out / "shards").iterdir()) == [Path(shard_name(k)).name for k in range(8)]
    rows = read_manifest(out)
    assert [row["record"] for row in rows] == list(range(8))

    with make_executor(1) as ex:
        build_dataset(spec, tmp_path / "whole", executor=ex, progress=False, log=None)
    a, b = shard_contents(out), shard_contents(tmp_path / "whole")
    assert a.keys() == b.keys()
    for shard in a:
        for name in a[shard]:
            np.testing.assert_array_equal(a[shard][name], b[shard][name], err_msg=f"{shard}:{name}")
    assert (out / "manifest.csv").read_text() == (tmp_path / "whole" / "manifest.csv").read_text()


# ------------------------------------------------------------------------------------------ spec errors
GOOD = """\
seed: 1
record:
  duration_s: 0.05
design:
  kind: grid
  parameters:
    load_n: [23.0, 42.6]
"""

BAD = [
    ("unknown top-level key", GOOD + "shards: 3\n", 8, "shards: unknown key"),
    ("unknown parameter", GOOD + "    lod_n: [1]\n", 8, "lod_n: unknown parameter (did you mean load_n"),
    ("value out of range", GOOD.replace("[23.0, 42.6]", "\n      - 23.0\n      - -5"), 9, "load_n: -5 is out of range"),
    ("distribution in a grid", GOOD.replace("[23.0, 42.6]", "{uniform: [1, 2]}"), 7, "a grid design takes lists"),
    (
        "log-uniform from zero",
        GOOD.replace("grid", "random\n  records: 3").replace("[23.0, 42.6]", "{log_uniform: [0, 5]}"),
        8,
        "log_uniform needs low > 0",
    ),
    ("random without records", GOOD.replace("grid", "random"), 4, "needs records: N"),
    ("unknown fault kind", GOOD + "    fault: [none, cage_race]\n", 8, "unknown defect kind 'cage_race'"),
    ("fault field without fault", GOOD + "    fault.width_mm: [0.1]\n", 8, "needs fault"),
    ("fault and defect flag", GOOD + "    fault: [none]\n    defect.enabled: [true]\n", 9, "both choose the defect"),
    ("sample rate per record", GOOD + "    sample_rate_hz: [12000]\n", 8, "record.sample_rate_hz"),
    ("negative duration", GOOD.replace("0.05", "-1"), 3, "-1 is out of range"),
    ("missing design", "record: {duration_s: 1}\n", 1, "missing 'design'"),
    (
        "record fails the model's cross-check",
        GOOD + "    fault: [outer_race]\n    fault.width_mm: [9.0]\n",
        6,
        "record 0 (load_n=23, fault=outer_race, fault.width_mm=9): defect.width_mm: 9 mm is not narrower than the ball",
    ),
    (
        "uniform on a name",
        GOOD.replace("grid", "lhs\n  records: 2").replace("load_n: [23.0, 42.6]", "grease: {uniform: [1, 2]}"),
        8,
        "uniform needs a numeric parameter; grease takes str",
    ),
    ("not YAML", "record: [1,\n", None, "not valid YAML"),
]


@pytest.mark.parametrize("text,line,needle", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_spec_errors_name_file_and_line(tmp_path, text, line, needle):
    path = write(tmp_path, text)
    with pytest.raises(DatasetSpecError if line is not None else ConfigError) as info:
        load_spec(path)
    message = str(info.value)
    assert "\n" not in message and needle in message, message
    if line is not None:
        assert message.startswith(f"{path}:{line}: "), message


def test_cli_spec_error_is_one_line_exit_2(tmp_path):
    path = write(tmp_path, GOOD + "    lod_n: [1]\n")
    r = cli(str(path), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    assert r.stderr.strip() == (
        f"bearing-sim dataset: error: {path}:8: lod_n: unknown parameter (did you mean load_n?) (bearing-sim params)"
    )
    assert not (tmp_path / "out").exists()  # nothing written before the spec is valid
    r = cli(str(write(tmp_path, GOOD, "good.yaml")), "--out", str(tmp_path / "out"), "--scheduler", "nonsense")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "bad scheduler address" in r.stderr
    assert not (tmp_path / "out").exists()


def test_help_documents_the_options(capsys):
    from bearing_sim_ros.cli.main import main

    assert main(["dataset", "--help"]) == 0
    text = capsys.readouterr().out
    for needle in ("SPEC.yaml", "--out DIR", "--workers N", "--scheduler ADDR", "--check", "manifest.csv"):
        assert needle in text
    assert 'f["signals"][i]' in text and "finished shards are kept" in text


def test_short_fault_names_give_the_long_labels(tmp_path):
    spec = load_spec(write(tmp_path, GOOD + "    fault: [outer, none]\n"))
    assert [r.label for r in spec.records] == ["outer_race", "none"] * 2
    assert [r.params["defect.enabled"] for r in spec.records] == [True, False] * 2

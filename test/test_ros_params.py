"""ROS parameter semantics of the nodes, through the real ``ros2`` command line (issue 10 items 1, 2, 4, 9;
issue 11 item 6).

* whole numbers for double parameters and numbers for string parameters, at start-up (``-p``) and at run time
  (``ros2 param set``), shown afterwards in the declared type (``ros2 param get`` / ``describe``);
* a bad value at start-up is one line naming the parameter and its range, non-zero exit, for every node;
* ``ros2 param dump`` then ``ros2 param load`` reloads cleanly; an actual change of a fixed parameter is
  refused with the restart reason;
* the shipped parameter files apply under a namespace (``/**:`` keys);
* ``--help`` of every executable: a usage, exit 0, no node.
"""

from __future__ import annotations

import os
import re
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import pick_domain_id  # noqa: E402

pytestmark = [pytest.mark.ros]


def domain(offset: int) -> int:
    """This module's DDS domain: ``$BEARING_TEST_DOMAIN`` (a fixed base) or one from the pid, plus ``offset``."""
    base = int(os.environ.get("BEARING_TEST_DOMAIN", pick_domain_id()))
    return base + offset


DOM = domain(0)


def ros2(ws, *args: str, timeout: float = 60.0):
    return ws.run(["ros2", *args], DOM, timeout=timeout)


def param_get(ws, node: str, name: str, dom: int = DOM, tries: int = 30):
    """``ros2 param get`` once the node is in the graph (right after start-up the CLI may answer "Node not
    found"); polled, at most ``tries`` times a second apart."""
    for _ in range(tries):
        got = ws.run(["ros2", "param", "get", node, name], dom, timeout=60)
        if got.returncode == 0 and got.stdout.strip():
            return got
        time.sleep(1.0)
    return got


def run_to_end(ws, args: list[str], dom: int, timeout: float = 120.0, cwd: Path | None = None):
    """Run a command that should end by itself: (exit code or None if it did not, its output). In its own
    process group, so a node that does not end (the defect) is stopped with its group, not orphaned."""
    import subprocess

    proc = ws.start(args, dom, cwd=cwd)
    try:
        proc.proc.wait(timeout)
        code = proc.proc.returncode
    except subprocess.TimeoutExpired:
        code = None
    finally:
        proc.stop(timeout=5.0)
    return code, proc.log()


def error_lines(out: str) -> list[str]:
    """What the node itself printed (ros2 run adds its own '[ros2run]: ...' line on failure)."""
    return [line for line in out.splitlines() if line.strip() and not line.startswith("[ros2run]")]


@pytest.fixture(scope="module")
def sensor(ros2_ws):
    """One sensor started as the README shows, with whole numbers for double parameters and a number for a
    string one: ``-p speed_rpm:=1500`` (double), ``-p bearing:=6205`` (string preset), ``-p
    sample_rate_hz:=10000`` (double)."""
    proc = ros2_ws.start(
        [
            "ros2",
            "run",
            "bearing_sim_ros",
            "bearing_sensor",
            "--ros-args",
            "-p",
            "speed_rpm:=1500",
            "-p",
            "bearing:=6205",
            "-p",
            "sample_rate_hz:=10000",
            "-p",
            "samples_per_message:=500",
        ],
        DOM,
        name="params_sensor",
    )
    try:
        if not proc.wait_for(r"simulator ready", timeout=120):
            pytest.fail("the sensor did not start:\n" + proc.log()[-3000:])
        param_get(ros2_ws, "/bearing_sensor", "load_n")  # the CLI sees the node (each test may run alone)
        yield proc
    finally:
        code = proc.stop()
        print(proc.log()[-1500:])
        assert code == 0, proc.log()[-3000:]


def test_whole_numbers_and_numeric_strings_at_startup(ros2_ws, sensor):
    assert sensor.alive(), sensor.log()[-3000:]
    assert "Traceback" not in sensor.log() and "InvalidParameterTypeException" not in sensor.log()
    for name, shown in (
        ("speed_rpm", "Double value is: 1500.0"),
        ("bearing", "String value is: 6205"),
        ("sample_rate_hz", "Double value is: 10000.0"),
        ("samples_per_message", "Integer value is: 500"),
    ):
        got = param_get(ros2_ws, "/bearing_sensor", name)
        assert got.returncode == 0 and shown in got.stdout, (name, got.stdout, got.stderr)
    described = ros2(ros2_ws, "param", "describe", "/bearing_sensor", "speed_rpm")
    assert "Type: double" in described.stdout and "Max value: 20000.0" in described.stdout, described.stdout


def test_whole_number_at_run_time(ros2_ws, sensor):
    got = ros2(ros2_ws, "param", "set", "/bearing_sensor", "load_n", "23")
    assert got.returncode == 0 and "Set parameter successful" in got.stdout, (got.stdout, got.stderr)
    assert "Double value is: 23.0" in ros2(ros2_ws, "param", "get", "/bearing_sensor", "load_n").stdout
    # the canonical spelling of a preset name is stored
    got = ros2(ros2_ws, "param", "set", "/bearing_sensor", "grease", "lgmt2")
    assert "Set parameter successful" in got.stdout, (got.stdout, got.stderr)
    assert "String value is: LGMT2" in ros2(ros2_ws, "param", "get", "/bearing_sensor", "grease").stdout
    # a bad run-time value: refused with the reason, nothing changes
    bad = ros2(ros2_ws, "param", "set", "/bearing_sensor", "load_n", "-4")
    assert "Setting parameter failed" in bad.stdout + bad.stderr and "load_n" in bad.stdout + bad.stderr
    assert "Double value is: 23.0" in ros2(ros2_ws, "param", "get", "/bearing_sensor", "load_n").stdout
    # in range, but the step would be unstable: refused at once (checked in the set callback), with the cause
    unstable = ros2(ros2_ws, "param", "set", "/bearing_sensor", "damping_ns_per_m", "5000")
    out = unstable.stdout + unstable.stderr
    assert "Setting parameter failed" in out and "damping_ns_per_m" in out, out
    assert "Double value is: 0.0" in ros2(ros2_ws, "param", "get", "/bearing_sensor", "damping_ns_per_m").stdout
    described = ros2(ros2_ws, "param", "describe", "/bearing_sensor", "load_n")
    assert "Type: double" in described.stdout and "Min value: 0.0" in described.stdout
    assert "Max value: 5000.0" in described.stdout, described.stdout


def test_dump_then_load_reloads_cleanly(ros2_ws, sensor, tmp_path):
    dump = ros2(ros2_ws, "param", "dump", "/bearing_sensor")
    assert dump.returncode == 0, dump.stderr
    path = tmp_path / "bearing_sensor.yaml"
    path.write_text(dump.stdout)
    n_params = len(re.findall(r"^\s+[A-Za-z_.]+: ", dump.stdout, flags=re.M))
    loaded = ros2(ros2_ws, "param", "load", "/bearing_sensor", str(path))
    lines = [ln for ln in (loaded.stdout + loaded.stderr).splitlines() if ln.startswith("Set parameter")]
    failed = [ln for ln in lines if "successful" not in ln]
    print(f"{len(lines)} lines, {len(failed)} failed: {failed}")
    assert len(lines) >= 50
    # rclpy's own start_type_description_service is read-only on every Jazzy node (C++ ones too): ROS
    # refuses to set it before any callback of ours runs. Every one of our parameters reloads.
    assert all("start_type_description_service" in ln for ln in failed), failed
    assert len(lines) - len(failed) >= n_params - 1
    # an actual change of a fixed parameter is still refused, with the restart reason
    changed = ros2(ros2_ws, "param", "set", "/bearing_sensor", "seed", "7")
    assert "Setting parameter failed" in changed.stdout + changed.stderr
    assert "restart" in changed.stdout + changed.stderr
    same = ros2(ros2_ws, "param", "set", "/bearing_sensor", "sample_rate_hz", "10000")  # its current value
    assert "Set parameter successful" in same.stdout, (same.stdout, same.stderr)
    assert sensor.alive()


def test_samples_per_message_bounded_at_run_time(ros2_ws, sensor):
    bad = ros2(ros2_ws, "param", "set", "/bearing_sensor", "samples_per_message", "10")  # 1000 messages/s
    out = bad.stdout + bad.stderr
    assert "Setting parameter failed" in out and "samples_per_message" in out and ">= 20" in out, out
    assert "Integer value is: 500" in ros2(ros2_ws, "param", "get", "/bearing_sensor", "samples_per_message").stdout


@pytest.mark.parametrize(
    "exe, args, names",
    [
        ("bearing_sensor", ["-p", "load_n:=-4.0"], ["load_n", "[0, 5000]"]),
        ("bearing_sensor", ["-p", "load_n:=-1.0"], ["load_n", "[0, 5000]"]),
        ("bearing_sensor", ["-p", "speed_rpm:=fast"], ["speed_rpm", "(0, 20000]"]),
        ("bearing_sensor", ["-p", "grease:=WD40"], ["grease", "LGEV2"]),
        ("bearing_sensor", ["-p", "samples_per_message:=2"], ["samples_per_message", ">= 40"]),
        ("bearing_sensor", ["-p", "damping_ns_per_m:=5000"], ["damping_ns_per_m", "solver.step_s"]),
        ("bearing_monitor", ["-p", "window_s:=0.0"], ["window_s", "[0.05, 60]"]),
        ("bearing_recorder", ["-p", "duration_s:=-1"], ["duration_s", "[0, 1e+07]"]),
    ],
)
def test_bad_startup_value_is_one_line(ros2_ws, exe, args, names):
    code, out = run_to_end(ros2_ws, ["ros2", "run", "bearing_sim_ros", exe, "--ros-args", *args], DOM + 1)
    lines = error_lines(out)
    print(out)
    assert code is not None and code != 0
    assert "Traceback" not in out
    assert len(lines) == 1 and lines[0].startswith(f"{exe}: "), lines
    for name in names:
        assert name in lines[0], (name, lines[0])


@pytest.mark.parametrize("case", ["missing file", "broken file", "bad -p rule"])
def test_unparsable_ros_arguments_are_one_line(ros2_ws, tmp_path, case):
    broken = tmp_path / "broken.yaml"
    broken.write_text("/**:\n  ros__parameters:\n    load_n: [1, 2\n")
    args = {
        "missing file": ["--params-file", str(tmp_path / "nowhere.yaml")],
        "broken file": ["--params-file", str(broken)],
        "bad -p rule": ["-p", "load_n"],
    }[case]
    code, out = run_to_end(ros2_ws, ["ros2", "run", "bearing_sim_ros", "bearing_sensor", "--ros-args", *args], DOM + 1)
    print(out)
    assert code is not None and code != 0 and "Traceback" not in out
    ours = [line for line in out.splitlines() if line.startswith("bearing_sensor: ")]
    assert len(ours) == 1 and "invalid ROS arguments" in ours[0], out
    # besides rcl's own "[ERROR] [rcl]: Failed to parse global arguments", nothing else
    others = [line for line in error_lines(out) if line not in ours and "[rcl]" not in line]
    assert others == [], others


def test_recorder_existing_output_is_one_line(ros2_ws, tmp_path):
    existing = tmp_path / "bag"
    existing.mkdir()
    code, out = run_to_end(
        ros2_ws,
        ["ros2", "run", "bearing_sim_ros", "bearing_recorder", "--ros-args", "-p", f"output:={existing}"],
        DOM + 1,
    )
    lines = error_lines(out)
    print(out)
    assert code is not None and code != 0 and "Traceback" not in out
    assert len(lines) == 1 and lines[0].startswith("bearing_recorder: ") and "output" in lines[0], lines


def _edited(src: Path, dst: Path, edits: dict[str, str]) -> Path:
    text = src.read_text()
    for key, value in edits.items():
        text, n = re.subn(rf"^(\s+){re.escape(key)}: .*$", rf"\g<1>{key}: {value}", text, flags=re.M)
        assert n == 1, key
    dst.write_text(text)
    return dst


def test_shipped_parameter_file_applies_in_a_namespace(ros2_ws, tmp_path):
    edited = _edited(
        ros2_ws.share_dir() / "config" / "sensor.yaml",
        tmp_path / "sensor.yaml",
        {"load_n": "31.5", "grease": '"LGEV2"', "samples_per_message": "400"},
    )
    proc = ros2_ws.start(
        [
            "ros2",
            "run",
            "bearing_sim_ros",
            "bearing_sensor",
            "--ros-args",
            "-r",
            "__ns:=/line1/b3",
            "--params-file",
            str(edited),
        ],
        DOM + 2,
        name="ns_sensor",
    )
    try:
        assert proc.wait_for(r"simulator ready", timeout=120), proc.log()[-3000:]
        for name, shown in (
            ("load_n", "Double value is: 31.5"),
            ("grease", "String value is: LGEV2"),
            ("samples_per_message", "Integer value is: 400"),
        ):
            got = param_get(ros2_ws, "/line1/b3/bearing_sensor", name, DOM + 2)
            assert shown in got.stdout, (name, got.stdout, got.stderr)
    finally:
        assert proc.stop() == 0, proc.log()[-3000:]


EXECUTABLES = {
    # executable: words its usage must contain (what it does, a parameter with type/default/unit/range/when,
    # a topic)
    "bearing_sensor": [
        "usage:",
        "virtual accelerometer",
        "load_n",
        "double",
        "42.6 N",
        "[0, 5000] N",
        "run time",
        "sample_rate_hz",
        "restart",
        "max_lag_s",
        "accel/batch",
        "/diagnostics",
    ],
    "bearing_monitor": ["usage:", "window_s", "double", "[0.05, 60] s", "accel/batch", "/diagnostics"],
    "bearing_recorder": ["usage:", "output", "string", "bag", "restart"],
    "bearing_param": ["usage:", "get", "set", "describe"],
}


@pytest.mark.parametrize("exe", sorted(EXECUTABLES))
@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_prints_usage_without_a_node(ros2_ws, tmp_path, exe, flag):
    code, out = run_to_end(ros2_ws, ["ros2", "run", "bearing_sim_ros", exe, flag], DOM + 1, timeout=60, cwd=tmp_path)
    assert code == 0, out[-3000:]
    for word in EXECUTABLES[exe]:
        assert word in out, (word, out[:3000])
    assert "[INFO]" not in out  # no node logged anything: none was created
    assert list(tmp_path.iterdir()) == []  # the recorder did not start a bag in the current directory


def test_run_all_help(ros2_ws, tmp_path):
    got = ros2_ws.run([sys.executable, "-m", "bearing_sim_ros.nodes.run_all", "--help"], DOM + 1, cwd=tmp_path)
    assert got.returncode == 0 and "usage:" in got.stdout and "--duration" in got.stdout, got.stderr


def test_monitor_takes_whole_numbers_and_numeric_strings(ros2_ws):
    """The same semantics in the monitor (through params.declare): a whole number for a double, a number for
    the string preset, then shown in the declared type."""
    proc = ros2_ws.start(
        ["ros2", "run", "bearing_sim_ros", "bearing_monitor", "--ros-args", "-p", "window_s:=2", "-p", "bearing:=6205"],
        DOM + 2,
        name="params_monitor",
    )
    try:
        shown = {}
        for _ in range(30):
            shown = {
                n: ros2_ws.run(["ros2", "param", "get", "/bearing_monitor", n], DOM + 2).stdout.strip()
                for n in ("window_s", "bearing")
            }
            if all(shown.values()) or not proc.alive():
                break
            time.sleep(1.0)
        assert shown == {"window_s": "Double value is: 2.0", "bearing": "String value is: 6205"}, (
            shown,
            proc.log()[-3000:],
        )
    finally:
        assert proc.stop() == 0, proc.log()[-3000:]


def test_recorder_help_lists_every_parameter_it_declares(ros2_ws, tmp_path):
    """The recorder's --help table names every parameter the running node declares (``topics``, a string array
    declared outside the schema table, was missing), except rclpy's own two."""
    code, help_text = run_to_end(ros2_ws, ["ros2", "run", "bearing_sim_ros", "bearing_recorder", "--help"], DOM + 3)
    assert code == 0, help_text[-2000:]
    in_help = set(re.findall(r"^  ([a-z_][a-z0-9_.]*)\s+(?:string|double|integer|bool)", help_text, re.M))
    proc = ros2_ws.start(
        ["ros2", "run", "bearing_sim_ros", "bearing_recorder", "--ros-args", "-p", f"output:={tmp_path / 'bag'}"],
        DOM + 3,
        name="help_recorder",
    )
    try:
        declared: set[str] = set()
        for _ in range(30):
            listed = ros2_ws.run(["ros2", "param", "list", "/bearing_recorder"], DOM + 3).stdout.split()
            declared = set(listed) - {"use_sim_time", "start_type_description_service"}
            if declared or not proc.alive():
                break
            time.sleep(0.5)
    finally:
        proc.stop()
    assert "topics" in declared
    assert declared == in_help, (declared ^ in_help, help_text[-2000:])

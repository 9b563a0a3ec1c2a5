"""Process helpers for tests and the benchmark: run nodes as real processes over DDS, probe them, clean up.

* Each test session uses its own ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
* Nodes start in their own process group (``start_new_session``); :meth:`NodeProcess.stop` sends SIGINT, then
  SIGTERM, then SIGKILL to the whole group, so nothing outlives a failing test.
* :class:`Probe` is an in-process rclpy node (own context) that records messages and calls parameter services.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def ros_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def pick_domain_id() -> int:
    """A domain id from the pid, within the safe range 1..101 (localhost only anyway)."""
    return 1 + (os.getpid() % 100)


class NodeProcess:
    """One node (``python -m module --ros-args ...``) in its own process group, output to a log file."""

    def __init__(
        self,
        module: str,
        params: dict[str, Any] | None = None,
        domain_id: int = 0,
        log_dir: str | Path = "/tmp",
        name: str | None = None,
        extra_args: list[str] | None = None,
    ):
        self.name = name or module.rsplit(".", 1)[-1]
        self.log_path = Path(log_dir) / f"{self.name}.log"
        args = [sys.executable, "-m", module] + list(extra_args or []) + ["--ros-args"]
        for k, v in (params or {}).items():
            args += ["-p", f"{k}:={_param_text(v)}"]
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            args,
            env=ros_env(domain_id),
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            cwd=str(REPO),
            preexec_fn=_die_with_parent,
        )
        self.pid = self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        try:
            return self.log_path.read_text()
        except OSError:
            return ""

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL to the process group; returns the exit code."""
        code = stop_process_group(self.proc, timeout)
        self._log.close()
        return code


def signal_group(pgid: int, sig: int) -> None:
    """Send ``sig`` to the process group ``pgid`` (a process started with ``start_new_session``), if any is left."""
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        pass


def stop_process_group(proc: subprocess.Popen, timeout: float, term_wait: float = 3.0) -> int | None:
    """SIGINT (what Ctrl-C sends), then SIGTERM, then SIGKILL to ``proc``'s process group, each after the
    previous one had its time; then SIGKILL to whatever of the group is left (children that outlived their
    parent). Returns the exit code."""

    def send(sig: int) -> None:
        signal_group(proc.pid, sig)

    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, term_wait), (signal.SIGKILL, term_wait)):
        if proc.poll() is not None:
            break
        send(sig)
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            continue
    send(signal.SIGKILL)
    return proc.returncode


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the test process dies, even by SIGKILL (Linux prctl)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _param_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process from /proc/<pid>/stat (s)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    return (int(fields[11]) + int(fields[12])) / tick


class Probe:
    """An in-process ROS node for tests: subscriptions that record, parameter service calls."""

    def __init__(self, domain_id: int, name: str = "test_probe"):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.RLock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutdown races
                if self._stop.is_set():
                    break
                raise

    def subscribe(self, msg_type, topic: str, callback: Callable | None = None, qos=None, keep: bool = True):
        """Record (receive_time_ns, msg) into the returned list; ``callback(msg)`` instead when given."""
        from rclpy.qos import qos_profile_sensor_data

        store: list = []

        def cb(msg):
            if callback is not None:
                callback(msg)
            if keep:
                with self.lock:
                    store.append((time.time_ns(), msg))

        self.node.create_subscription(msg_type, topic, cb, qos if qos is not None else qos_profile_sensor_data)
        return store

    def set_parameters(self, node_name: str, values: dict[str, Any], atomic: bool = True, timeout: float = 20.0):
        """Call ``/<node>/set_parameters[_atomically]``; returns the list of SetParametersResult."""
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically
        from rclpy.parameter import Parameter

        srv_type = SetParametersAtomically if atomic else SetParameters
        name = f"/{node_name}/set_parameters" + ("_atomically" if atomic else "")
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f"service {name} not available")
            req = srv_type.Request()
            req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
            future = client.call_async(req)
            deadline = time.monotonic() + timeout
            while not future.done():
                if time.monotonic() > deadline:
                    raise TimeoutError(f"service {name} did not answer")
                time.sleep(0.01)
            res = future.result()
            return [res.result] if atomic else list(res.results)
        finally:
            self.node.destroy_client(client)

    def get_parameters(self, node_name: str, names: list[str], timeout: float = 10.0) -> list:
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        client = self.node.create_client(GetParameters, f"/{node_name}/get_parameters")
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError("get_parameters not available")
            future = client.call_async(GetParameters.Request(names=names))
            deadline = time.monotonic() + timeout
            while not future.done():
                if time.monotonic() > deadline:
                    raise TimeoutError("get_parameters did not answer")
                time.sleep(0.01)
            return [parameter_value_to_python(v) for v in future.result().values]
        finally:
            self.node.destroy_client(client)

    def wait_for(self, predicate: Callable[[], bool], timeout: float, interval: float = 0.05) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return True
            time.sleep(interval)
        with self.lock:
            return predicate()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            if self.context.ok():
                self.rclpy.shutdown(context=self.context)

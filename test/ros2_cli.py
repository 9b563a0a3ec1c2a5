"""Drive the package with the real ROS 2 command line, as a ROS user does.

The ``ros2`` command, ``launch`` and ``launch_testing`` are not on PyPI; ``scripts/setup-venv.sh`` installs the
unmodified Jazzy sources from ``../shared/ros2cli`` into ``.venv`` and ``colcon-common-extensions`` from PyPI.
:class:`Ros2Workspace` builds this package with ``colcon build`` into a scratch workspace and gives every
command the environment that ``source install/setup.bash`` would give, so ``ros2 run bearing_sim_ros ...`` and
``ros2 launch bearing_sim_ros ...`` find the package exactly as on a full ROS 2 install.

Without the CLI these tests skip, except under CI (``CI`` set), where a missing CLI is a failure.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import signal_group, stop_process_group  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


class CommandTimeout(subprocess.TimeoutExpired):
    """A command of :meth:`Ros2Workspace.run` ran past its timeout; the message ends with its stderr (the
    faulthandler's tracebacks of where it hung)."""

    def __str__(self) -> str:
        err = self.stderr or ""
        return f"{super().__str__()}; its stderr (last 4000 characters):\n{err[-4000:]}"


def ros2_available() -> bool:
    """True when the ``ros2`` command and colcon are installed beside this interpreter."""
    return (VENV_BIN / "ros2").is_file() and (VENV_BIN / "colcon").is_file()


def require_ros2() -> None:
    """Skip the calling test without the ros2 CLI; under CI (``CI`` set) fail instead."""
    import pytest

    if ros2_available():
        return
    why = f"the real ros2 CLI is not installed in {VENV_BIN} (scripts/setup-venv.sh installs it from ../shared/ros2cli)"
    if os.environ.get("CI"):
        pytest.fail(why)
    pytest.skip(why)


def _sourced_env(setup_bash: Path, base: dict[str, str]) -> dict[str, str]:
    """The environment after ``source setup_bash`` in bash, starting from ``base``."""
    out = subprocess.run(
        ["bash", "-c", f'source "{setup_bash}" >/dev/null && env -0'], env=base, capture_output=True, check=True
    )
    env = {}
    for item in out.stdout.split(b"\0"):
        if b"=" in item:
            k, v = item.split(b"=", 1)
            env[k.decode()] = v.decode()
    return env


class Ros2Process:
    """A ``ros2 ...`` command in the background, in its own process group, its output in a log file."""

    def __init__(self, args: list[str], env: dict[str, str], log_path: Path, cwd: Path | None = None):
        self.args = list(args)
        self.log_path = Path(log_path)
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            self.args,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            cwd=str(cwd) if cwd else None,
        )
        self.pid = self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    @property
    def returncode(self) -> int | None:
        return self.proc.poll()

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def wait_for(self, pattern: str, timeout: float) -> bool:
        """Wait until ``pattern`` (a regex) appears in the output, or the process ends, or ``timeout`` s pass."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if rx.search(self.log()):
                return True
            if not self.alive():
                return bool(rx.search(self.log()))
            time.sleep(0.1)
        return bool(rx.search(self.log()))

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, timeout: float = 15.0) -> int | None:
        """SIGINT (what Ctrl-C sends), then SIGTERM, then SIGKILL to the process group; the exit code."""
        code = stop_process_group(self.proc, timeout, term_wait=5.0)
        if not self._log.closed:
            self._log.close()
        return code


def _seed_numba_cache(prefix: Path) -> int:
    """Copy the checkout's numba cache (``__pycache__/*.nbi``, ``*.nbc``; scripts/setup-venv.sh compiles it) into
    the colcon-installed copy of the package under ``prefix``; returns the number of files copied.

    The nodes run from that copy, and numba caches next to a module's file, so each scratch workspace would
    compile the kernels again in its first node (the fleet's drivers alone 2-3 min on this machine). numba checks
    an index against its source's size and modification time; the install keeps the time to the second only,
    so the installed module gets its source's exact time. A module whose installed copy differs in size (or a
    stale cache) is compiled as before."""
    site = next(iter(sorted(prefix.glob("lib/python*/site-packages/bearing_sim_ros"))), None)
    if site is None:
        return 0
    copied = 0
    package = REPO / "bearing_sim_ros"
    for source in package.rglob("*.py"):
        cached = sorted(source.parent.glob(f"__pycache__/{source.stem}.*.nb[ic]"))
        installed = site / source.relative_to(package)
        if not cached or not installed.is_file() or installed.stat().st_size != source.stat().st_size:
            continue
        shutil.copystat(source, installed)
        (installed.parent / "__pycache__").mkdir(exist_ok=True)
        for c in cached:
            shutil.copy2(c, installed.parent / "__pycache__" / c.name)
            copied += 1
    return copied


class Ros2Workspace:
    """This package ``colcon build``-ed into ``root``; commands run as after ``source install/setup.bash``."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.processes: list[Ros2Process] = []
        self._domains: set[int] = set()  # the ros2 CLI starts a daemon per domain: stopped in close()
        src = self.root / "src"
        src.mkdir(parents=True, exist_ok=True)
        link = src / "bearing_sim_ros"
        if not link.exists():
            link.symlink_to(REPO)
        base = dict(os.environ)
        base["PATH"] = f"{VENV_BIN}{os.pathsep}{base.get('PATH', '')}"
        base["VIRTUAL_ENV"] = str(VENV_BIN.parent)
        base["AMENT_PREFIX_PATH"] = str(VENV_BIN.parent)
        base.pop("PYTHONPATH", None)
        build = subprocess.run(
            [str(VENV_BIN / "colcon"), "build", "--base-paths", "src"],
            cwd=self.root,
            env=base,
            capture_output=True,
            text=True,
        )
        if build.returncode != 0:
            raise RuntimeError(f"colcon build failed:\n{build.stdout[-3000:]}\n{build.stderr[-3000:]}")
        self.build_output = build.stdout
        _seed_numba_cache(self.root / "install" / "bearing_sim_ros")
        self._env = _sourced_env(self.root / "install" / "setup.bash", base)
        self._env["PYTHONUNBUFFERED"] = "1"
        self._env["RCUTILS_COLORIZED_OUTPUT"] = "0"

    def env(self, domain_id: int) -> dict[str, str]:
        """The sourced environment, DDS kept on this host in ``domain_id``."""
        self._domains.add(int(domain_id))
        env = dict(self._env)
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        return env

    def run(
        self, args: list[str], domain_id: int, timeout: float = 60.0, check: bool = False, cwd: Path | None = None
    ) -> subprocess.CompletedProcess:
        """Run a command to completion (text output captured).

        The command runs in its own process group with Python's faulthandler on: past ``timeout`` the whole
        group gets SIGABRT, so every Python process in it (``ros2 run`` and the node it started) prints where
        it hangs into the captured stderr, then SIGKILL; the TimeoutExpired raised carries that output and no
        process of the command outlives it."""
        env = dict(self.env(domain_id), PYTHONFAULTHANDLER="1")
        proc = subprocess.Popen(
            args,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            stdin=subprocess.DEVNULL,
            cwd=str(cwd) if cwd else None,
            start_new_session=True,
        )
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            signal_group(proc.pid, signal.SIGABRT)
            try:
                out, err = proc.communicate(timeout=10.0)
            except subprocess.TimeoutExpired:
                signal_group(proc.pid, signal.SIGKILL)
                out, err = proc.communicate()
            signal_group(proc.pid, signal.SIGKILL)  # what the abort left of the group
            raise CommandTimeout(args, timeout, output=out, stderr=err) from None
        result = subprocess.CompletedProcess(args, proc.returncode, out, err)
        if check:
            result.check_returncode()
        return result

    def start(self, args: list[str], domain_id: int, name: str | None = None, cwd: Path | None = None) -> Ros2Process:
        """Start a command in the background; :meth:`close` stops whatever is still running."""
        name = name or re.sub(r"[^A-Za-z0-9_.-]+", "_", "_".join(args[:4]))[:80]
        log_dir = self.root / "logs"
        log_dir.mkdir(exist_ok=True)
        p = Ros2Process(args, self.env(domain_id), log_dir / f"{name}_{len(self.processes)}.log", cwd=cwd)
        self.processes.append(p)
        return p

    def close(self) -> None:
        """Stop what is still running, and the ros2 daemons the commands started (one per domain)."""
        for p in self.processes:
            p.stop(timeout=5.0)
        self.processes.clear()
        for domain in sorted(self._domains):
            env = dict(self._env, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
            subprocess.run(
                ["ros2", "daemon", "stop"], env=env, capture_output=True, timeout=30, stdin=subprocess.DEVNULL
            )
        self._domains.clear()

    @property
    def install_prefix(self) -> Path:
        return self.root / "install" / "bearing_sim_ros"

    def share_dir(self) -> Path:
        return self.install_prefix / "share" / "bearing_sim_ros"

    def remove(self) -> None:
        self.close()
        shutil.rmtree(self.root, ignore_errors=True)

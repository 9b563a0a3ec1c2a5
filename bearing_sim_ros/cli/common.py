"""Arguments and input checks shared by several subcommands.

Every check here runs before a command starts its work (simulation, analysis, fit) and reports a problem
as a :class:`~.errors.UserError` (one line on stderr, exit code 2)."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path

from ..model.config import ConfigError, SimConfig, clip, load_config
from .errors import UserError


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are one line ``prog: error: ...`` (exit 2)."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(2, f"{self.prog}: error: {clip(message, 400)} (see {self.prog} --help)\n")


# ------------------------------------------------------------------------------------------ numbers
def _number_type(
    kind: type, low: float | None, high: float | None, low_open: bool, unit: str
) -> Callable[[str], float]:
    fmt = (lambda v: str(int(v))) if kind is int else (lambda v: f"{v:g}")
    lo_txt = "-inf" if low is None else fmt(low)
    hi_txt = "inf" if high is None else fmt(high)
    left = "(" if low_open or low is None else "["
    right = ")" if high is None else "]"
    allowed = f"{left}{lo_txt}, {hi_txt}{right}{(' ' + unit) if unit else ''}"
    what = "an integer" if kind is int else "a number"

    def convert(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{clip(text, 60)!r} is not {what}; allowed {allowed}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{clip(text, 60)!r} is not a finite number; allowed {allowed}")
        if (low is not None and (value <= low if low_open else value < low)) or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{clip(text, 60)} is out of range; allowed {allowed}")
        return value

    convert.__name__ = "integer" if kind is int else "number"  # argparse names the type in its messages
    return convert


def positive_float(high: float | None = None, unit: str = "") -> Callable[[str], float]:
    """``argparse`` type: a finite float in (0, ``high``] (``unit`` is shown in the message)."""
    return _number_type(float, 0.0, high, True, unit)


def float_range(low: float, high: float, unit: str = "") -> Callable[[str], float]:
    """``argparse`` type: a finite float in [``low``, ``high``]."""
    return _number_type(float, low, high, False, unit)


def int_range(low: int, high: int | None = None) -> Callable[[str], int]:
    """``argparse`` type: an integer in [``low``, ``high``]."""
    return _number_type(int, low, high, False, "")


# ------------------------------------------------------------------------------------------ config
def add_config_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", metavar="YAML", help="model parameters (flat or nested names, or a ROS parameter file)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override one parameter, e.g. --set load_n=23 --set effects.slip.enabled=true",
    )


def config_from_args(args: argparse.Namespace, realism: str | None = None) -> SimConfig:
    """The configuration of ``--config`` and ``--set``; ``realism`` where neither gives one (``None``: the
    schema's, clean)."""
    try:
        return load_config(args.config, args.overrides, realism=realism)
    except ConfigError as exc:
        raise UserError(str(exc)) from None


# ------------------------------------------------------------------------------------------ recordings
def read_input_recording(
    path: str | os.PathLike, channel: str | None = None, fs: float | None = None, rpm: float | None = None
):
    """:func:`~bearing_sim_ros.io.recordings.read_recording` for a file named by the user: any problem is
    one :class:`UserError` naming the file; a shaft speed from the file that is not positive is refused;
    the reader's warnings are printed as one line each if the file is usable (dropped if it is not)."""
    from ..io.recordings import RecordingError, read_recording

    name = _show_path(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rec = read_recording(path, channel=channel, fs=fs, rpm=rpm)
        except RecordingError as exc:
            raise UserError(clip(str(exc), 400)) from None
        except (ValueError, TypeError, KeyError, IndexError, OSError) as exc:
            raise UserError(f"{name}: cannot read ({type(exc).__name__}: {clip(str(exc), 150)})") from None
    for w in caught:
        print(f"bearing-sim: warning: {name}: {clip(str(w.message), 200)}", file=sys.stderr)
    if rec.rpm is not None and not (math.isfinite(rec.rpm) and rec.rpm > 0):
        raise UserError(f"{name}: the shaft speed in the file, {rec.rpm:g} r/min, is not a positive number; give --rpm")
    return rec


# ------------------------------------------------------------------------------------------ outputs
def add_force_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")


def _show_path(path: str | os.PathLike) -> str:
    return clip(os.fspath(path), 160)


def _check_can_write_in(directory: Path, option: str, target: str | os.PathLike) -> None:
    """``directory`` exists, or can be created; files can be created in it."""
    probe_dir = directory
    while not probe_dir.exists():
        if probe_dir.parent == probe_dir:
            break
        probe_dir = probe_dir.parent
    if probe_dir.exists() and not probe_dir.is_dir():
        raise UserError(f"{option} {_show_path(target)}: {_show_path(probe_dir)} is a file, not a directory")
    try:
        if probe_dir == directory:
            fd, name = tempfile.mkstemp(dir=directory, prefix=".bearing-sim-probe-")
            os.close(fd)
            os.unlink(name)
        else:
            os.rmdir(tempfile.mkdtemp(dir=probe_dir, prefix=".bearing-sim-probe-"))
    except OSError as exc:
        action = "write in" if probe_dir == directory else "create directories in"
        raise UserError(
            f"{option} {_show_path(target)}: cannot {action} {_show_path(probe_dir)} ({exc.strerror})"
        ) from None


def _guard_path(check: Callable) -> Callable:
    """Turn an invalid path (a NUL byte, a name too long for the file system) into one :class:`UserError`."""
    import functools

    @functools.wraps(check)
    def wrapper(path, option, *args, **kwargs):
        if "\0" in os.fspath(path):
            raise UserError(f"{option} {_show_path(path)!r}: a path cannot contain a NUL byte")
        if not os.fspath(path).strip():
            raise UserError(f"{option}: empty path")
        try:
            return check(path, option, *args, **kwargs)
        except (OSError, ValueError) as exc:
            raise UserError(
                f"{option} {_show_path(path)}: invalid path ({getattr(exc, 'strerror', None) or exc})"
            ) from None

    return wrapper


@_guard_path
def check_output_file(path: str | os.PathLike, option: str, force: bool, suffixes: Iterable[str] | None = None) -> Path:
    """Check, before any work, that ``path`` can be written: a known suffix (if ``suffixes``), not a
    directory, its directory existing or creatable and writable, and no existing file unless ``force``."""
    p = Path(path)
    if suffixes is not None:
        allowed = tuple(suffixes)
        if p.suffix.lower() not in allowed:
            raise UserError(
                f"{option} {_show_path(path)}: unknown output format {p.suffix or '(no suffix)'!r}; "
                f"allowed: {', '.join(allowed)}"
            )
    if p.is_dir():
        raise UserError(f"{option} {_show_path(path)}: is a directory, expected a file name")
    if p.exists() or p.is_symlink():
        if not force:
            raise UserError(f"{option} {_show_path(path)}: exists; give --force to overwrite it")
        if not p.is_file():
            raise UserError(f"{option} {_show_path(path)}: exists and is not a regular file")
        if not os.access(p, os.W_OK):
            raise UserError(f"{option} {_show_path(path)}: exists and is not writable")
    _check_can_write_in(p.parent if str(p.parent) else Path("."), option, path)
    return p


@_guard_path
def check_output_dir(path: str | os.PathLike, option: str, force: bool, names: Iterable[str]) -> Path:
    """Check, before any work, that directory ``path`` can hold the files ``names``: it is a directory or
    can be created, is writable, and holds none of ``names`` unless ``force``."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"{option} {_show_path(path)}: is a file, expected a directory")
    _check_can_write_in(p, option, path)
    if p.is_dir():
        existing = [n for n in names if (p / n).exists() or (p / n).is_symlink()]
        if existing and not force:
            more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
            raise UserError(f"{option} {_show_path(path)}: {existing[0]}{more} exists; give --force to overwrite")
        for n in existing:
            if (p / n).is_dir():
                raise UserError(f"{option} {_show_path(path)}: {n} is a directory; will not overwrite it")
    return p


BAG_FILE_SUFFIXES = (".mcap", ".yaml")


@_guard_path
def check_output_bag_dir(path: str | os.PathLike, option: str, force: bool) -> Path:
    """A rosbag2 directory output: must not exist, or (with ``force``) be a bag directory
    (``metadata.yaml`` and ``.mcap`` files only), which :func:`remove_bag_dir` then removes."""
    p = Path(path)
    if p.exists() or p.is_symlink():
        if not force:
            raise UserError(f"{option} {_show_path(path)}: exists; give --force to overwrite it")
        if not p.is_dir() or p.is_symlink():
            raise UserError(f"{option} {_show_path(path)}: exists and is not a bag directory; will not replace it")
        entries = list(p.iterdir())
        if entries and not (
            all(e.is_file() and e.suffix in BAG_FILE_SUFFIXES for e in entries) and (p / "metadata.yaml").is_file()
        ):
            raise UserError(
                f"{option} {_show_path(path)}: exists and holds files other than a bag's "
                "(metadata.yaml, *.mcap); will not replace it even with --force"
            )
    _check_can_write_in(p.parent if str(p.parent) else Path("."), option, path)
    return p


def remove_bag_dir(path: Path) -> None:
    """Remove a bag directory accepted by :func:`check_output_bag_dir` (with ``--force``)."""
    if path.is_dir():
        shutil.rmtree(path)


def plot_suffixes() -> tuple[str, ...]:
    """File suffixes matplotlib can write (``.png``, ``.pdf``, ``.svg``, ...)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple("." + s for s in sorted(FigureCanvasBase.get_supported_filetypes()))

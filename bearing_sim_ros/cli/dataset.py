"""``bearing-sim dataset``: a labelled set of simulated recordings (HDF5 shards + manifest) over a grid or a
random design of conditions, on local worker processes or a Dask cluster; resumable."""

from __future__ import annotations

import argparse

from ..model.config import ConfigError
from .common import int_range
from .errors import UserError

EPILOG = """\
The spec (YAML) gives the design: see config/datasets/example.yaml (a grid) and random.yaml (a Latin
hypercube). Output in DIR: dataset.json (spec, sizes, units, complete: true/false), manifest.csv (one row
per record: record, shard, row, label, fault_width_mm, effects, rms_m_s2, every model parameter) and
shards/shard-NNNNN.h5 (h5py: f["signals"][i] is record i of the shard, float32 m/s^2; f["label"],
f["fault_width_mm"], f["effects"], f["params/<name>"] beside it).

A shard is written under a temporary name and renamed when complete. Run the same command again after an
interruption: the finished shards are kept and only the missing ones are computed; a directory holding a
dataset of another spec is refused. Every record has its own seed (from the design seed and its index), so
the data are the same with any --workers or --scheduler.
"""


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "dataset",
        help="a labelled dataset of simulated recordings (HDF5 shards + manifest) over a design of conditions",
        description="Simulate every record of a design of conditions (a grid, a random or a Latin-hypercube "
        "design over load, speed, grease, defect kind and size, effects, noise) and write them as HDF5 shards "
        "with a manifest, for training and testing fault classifiers.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("spec", metavar="SPEC.yaml", help="the dataset spec (YAML)")
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="output directory (new, empty, or this spec's to resume)"
    )
    parser.add_argument(
        "--workers",
        type=int_range(1, 1024),
        default=None,
        metavar="N",
        help="worker processes (default: every core this process may use; 1: serial, in this process); "
        "with --scheduler local, the LocalCluster's worker count",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDR",
        default=None,
        help="run on Dask: tcp://HOST:PORT of a running scheduler, or 'local' for a LocalCluster on this machine",
    )
    parser.add_argument(
        "--check", action="store_true", help="validate the spec and print the design's size; simulate nothing"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..workflows.dataset import DatasetError, build_dataset, check_out_dir, load_spec

    spec = load_spec(args.spec)  # DatasetSpecError (a ConfigError): one line FILE:LINE: ..., exit 2
    if not args.out.strip():
        raise UserError("--out: empty path")
    if "\0" in args.out:
        raise UserError("--out: a path cannot contain a NUL byte")
    try:
        done, missing = check_out_dir(spec, args.out)
    except DatasetError as exc:
        raise UserError(str(exc)) from None
    kinds = sorted({r.label for r in spec.records})
    shards = f"{spec.n_shards} shard{'s' if spec.n_shards != 1 else ''}"
    print(
        f"{spec.source}: {len(spec.records)} record{'s' if len(spec.records) != 1 else ''} ({spec.kind} design over "
        f"{', '.join(a.name for a in spec.axes) or 'nothing'}), {spec.duration_s:g} s each at "
        f"{spec.sample_rate_hz:g} Hz ({spec.simulated_s:g} s simulated), {shards}; "
        f"labels: {', '.join(kinds)}"
    )
    if args.check:
        if done:
            print(f"{args.out}: {len(done)} of {spec.n_shards} shards already complete")
        return 0
    from concurrent.futures import BrokenExecutor

    from ..batch.executor import SchedulerError, TaskError

    try:
        build_dataset(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.quiet,
            log=print,
        )
    except SchedulerError as exc:
        raise UserError(str(exc)) from None
    except (TaskError, BrokenExecutor) as exc:
        raise UserError(
            f"{type(exc).__name__}: {exc}; the finished shards are kept: run the same command again to resume"
        ) from None
    except (DatasetError, ConfigError) as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        raise UserError(f"--out {args.out}: {exc.strerror or exc}") from None
    return 0

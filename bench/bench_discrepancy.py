"""Hidden-effect benchmark of the discrepancy workflow: confusion matrix, parameter errors, gap, timing.

    python bench/bench_discrepancy.py --draws 3 --none 6 --pairs 10 --duration 1.0 --workers 2 \\
        --json docs/bench_discrepancy.json

``--scheme krogstad_rk4`` makes the records and the search with the exponential kernel (faster at these light
loads; the stored results are rk4's, so the comparison then reports named effects, not digits).

The cases run on the batch executor (bearing_sim_ros.batch): ``--workers N`` local worker processes (default: all
cores), ``--scheduler tcp://host:8786`` a Dask cluster; one case per task, each case's search serial inside its
worker (the cases are the coarsest independent unit: no communication, no idle worker until the last cases).

Each case: the generator (bearing_sim_ros.discrepancy.generator, kept apart from the workflow) simulates a
record with hidden effects at random parameters inside the catalogue bounds, random sensor noise and a random
transmission gain; the workflow sees only the signal and the operating conditions.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time

import numpy as np


def run_case(case):
    from bearing_sim_ros.discrepancy.generator import cwru_like_base, generate
    from bearing_sim_ros.discrepancy.report import run_discrepancy
    from bearing_sim_ros.model.config import SimConfig

    effects, seed, duration, scheme = case
    base = {**cwru_like_base(), "solver.scheme": scheme}  # the same model for the record and the search
    rng = np.random.default_rng(seed)
    x, truth = generate(list(effects), rng, base=base, duration_s=duration)
    t0 = time.perf_counter()
    res = run_discrepancy(x, SimConfig(base), progress=False)
    elapsed = time.perf_counter() - t0
    found = {}
    for s in res.steps:
        found[s.fit.effect] = {"params": s.fit.params, "unc": s.fit.uncertainty}
    perr = {}
    for k, v in truth["parameters"].items():
        if k.endswith(".enabled"):
            continue
        eff = k.split(".")[1]
        if eff in found and k in found[eff]["params"]:
            est = found[eff]["params"][k]
            lo, hi = found[eff]["unc"].get(k, [est, est])
            rel = abs(est - v) / abs(v)
            perr[k] = {"truth": v, "fit": est, "rel_err": rel, "ok": bool(rel <= 0.2 or lo <= v <= hi)}
    return {
        "hidden": list(effects),
        "found": list(found),
        "seed": seed,
        "gap_before": res.baseline.gap,
        "gap_after": res.final.gap,
        "param_errors": perr,
        "elapsed_s": elapsed,
        "n_sims": res.problem.n_evals,
        "gain": truth["gain"],
        "noise_fraction": truth["noise_fraction"],
    }


STORED = "docs/bench_discrepancy.json"


def compare_to_stored(r: dict, stored: dict | None) -> str:
    """``"identical"`` when case ``r`` has the stored case's named effects, fitted parameters, gaps and number of
    simulations (floats to the stored digits: JSON keeps every digit, so equal means equal); ``"same to 1e-8"``
    when only the gaps differ, by at most 1e-8 relative; else what differs; ``"not stored"`` when there is no
    stored case with this seed."""
    if stored is None:
        return "not stored"
    if stored["hidden"] != r["hidden"]:
        return f"stored case {stored['seed']} hides {stored['hidden']}, not {r['hidden']}"
    diffs = []
    close = []  # gaps equal to 1e-8 relative only (the last digits: BLAS summation order, e.g. its thread count)
    if stored["found"] != r["found"]:
        diffs.append(f"found {r['found']} (stored {stored['found']})")
    for k in ("gap_before", "gap_after", "n_sims"):
        if float(stored[k]) != float(r[k]):
            near = k != "n_sims" and abs(float(r[k]) - float(stored[k])) <= 1e-8 * abs(float(stored[k]))
            (close if near else diffs).append(f"{k} {r[k]:.17g} (stored {stored[k]:.17g})")
    fits = {k: v["fit"] for k, v in r["param_errors"].items()}
    old = {k: v["fit"] for k, v in stored["param_errors"].items()}
    if fits.keys() != old.keys():
        diffs.append(f"fitted {sorted(fits)} (stored {sorted(old)})")
    for k in fits.keys() & old.keys():
        if float(fits[k]) != float(old[k]):
            diffs.append(f"{k.split('.')[-1]} {fits[k]:.17g} (stored {old[k]:.17g})")
    if diffs:
        return "differs: " + "; ".join(diffs + close)
    return "identical" if not close else "same to 1e-8: " + "; ".join(close)


def time_full_workflow(seed: int, duration: float = 2.0, effects=("housing_resonance", "slip")) -> dict:
    """The whole workflow through the CLI (read a .csv, two selection rounds, report, figures, model.yaml) on
    a ``duration`` s record with two hidden effects (the most expensive path: two accepted steps)."""
    import tempfile
    from pathlib import Path

    from bearing_sim_ros.cli.main import main as cli
    from bearing_sim_ros.discrepancy.generator import generate

    x, truth = generate(list(effects), np.random.default_rng(seed), duration_s=duration)
    fs = truth["base"]["sample_rate_hz"]
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "meas.csv"
        np.savetxt(path, np.column_stack([np.arange(x.size) / fs, x]), delimiter=",", header="t,accel", comments="")
        cond = Path(d) / "cond.yaml"
        cond.write_text(
            "\n".join(f"{k}: {v!r}" if isinstance(v, str) else f"{k}: {v}" for k, v in truth["base"].items()) + "\n"
        )
        t0 = time.perf_counter()
        cli(
            [
                "discrepancy",
                "--measured",
                str(path),
                "--conditions",
                str(cond),
                "--duration",
                str(duration),
                "--out",
                str(Path(d) / "out"),
                "--quiet",
            ]
        )
        el = time.perf_counter() - t0
        rep = json.loads((Path(d) / "out" / "report.json").read_text())
    return {
        "duration_s": duration,
        "hidden": list(effects),
        "found": rep["conclusion"],
        "elapsed_s": el,
        "n_simulations": rep["n_simulations"],
    }


def main():
    from bearing_sim_ros.discrepancy.generator import HIDDEN_CANDIDATES
    from bearing_sim_ros.model.config import param_specs

    ap = argparse.ArgumentParser()
    ap.add_argument("--draws", type=int, default=3)
    ap.add_argument("--none", type=int, default=6)
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: all cores; 1: serial, here)"
    )
    ap.add_argument("--jobs", type=int, dest="workers", help="the former name of --workers")
    ap.add_argument("--scheduler", help="a Dask scheduler (tcp://host:8786) or 'local' (a LocalCluster)")
    ap.add_argument("--effects", default=",".join(HIDDEN_CANDIDATES))
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument(
        "--scheme",
        default="rk4",
        choices=param_specs()["solver.scheme"].choices,
        help="solver.scheme of the hidden-effect records and of the search (the stored file: rk4)",
    )
    ap.add_argument("--json", help="write the results here (never the stored file unless --overwrite-stored)")
    ap.add_argument(
        "--compare",
        default=STORED,
        metavar="JSON",
        help=f"stored results to compare each case with (same seed; default {STORED}; '' to skip)",
    )
    ap.add_argument("--overwrite-stored", action="store_true", help="allow --json to be the --compare file")
    ap.add_argument(
        "--only",
        default="",
        help="run only the cases (same seeds) whose hidden effects include one "
        "of these (comma-separated); with --merge: after a change that concerns these effects",
    )
    ap.add_argument(
        "--kinds",
        default="none,single,pair",
        help="which cases to run (same seeds): none, single, pair (comma-separated)",
    )
    ap.add_argument(
        "--merge",
        metavar="JSON",
        help="a previous run's JSON: its cases are kept except those run "
        "now (same seed), and the table is printed over the merged set",
    )
    ap.add_argument(
        "--timing-duration", type=float, default=2.0, help="time the whole CLI workflow on a record this long (0: skip)"
    )
    a = ap.parse_args()
    import os

    stored_by_seed: dict = {}
    if a.compare and os.path.isfile(a.compare):
        if a.json and os.path.realpath(a.json) == os.path.realpath(a.compare) and not a.overwrite_stored:
            sys.exit(f"bench_discrepancy: --json {a.json} is the stored file compared with (--overwrite-stored)")
        with open(a.compare) as fh:
            stored_by_seed = {r["seed"]: r for r in json.load(fh)["results"]}
    effs = [e for e in a.effects.split(",") if e]
    cases = []
    s = a.seed
    for e in effs:
        for _ in range(a.draws):
            cases.append(((e,), s, a.duration, a.scheme))
            s += 1
    for _ in range(a.none):
        cases.append(((), s, a.duration, a.scheme))
        s += 1
    pairs = list(itertools.combinations(effs, 2))
    rng = np.random.default_rng(a.seed)
    # distinct pairs (random order) while there are any left, so that a few pairs cover many combinations
    picks = [j for _ in range(-(-a.pairs // len(pairs))) for j in rng.permutation(len(pairs))][: a.pairs]
    for j in picks:
        cases.append((tuple(pairs[j]), s, a.duration, a.scheme))
        s += 1
    only = {e for e in a.only.split(",") if e}
    if only:
        cases = [c for c in cases if only & set(c[0])]
    kinds = {"none": 0, "single": 1, "pair": 2}
    keep = {kinds[k] for k in a.kinds.split(",") if k}
    cases = [c for c in cases if len(c[0]) in keep]
    from bearing_sim_ros.batch import SchedulerError, make_executor

    t0 = time.perf_counter()
    results = []
    try:
        executor = make_executor(a.workers, a.scheduler)
    except (SchedulerError, ValueError) as exc:
        sys.exit(f"bench_discrepancy: {exc}")
    with executor as ex:
        a.workers = ex.n_workers
        print(f"{len(cases)} cases on {ex.kind}, {ex.n_workers} worker(s)", flush=True)
        # each case is printed (and kept in the JSON) as soon as it is done; the JSON keeps case order
        done: dict = {}
        for i, r in ex.as_completed(run_case, cases, desc="cases"):
            if stored_by_seed:
                r["vs_stored"] = compare_to_stored(r, stored_by_seed.get(r["seed"]))
            done[i] = r
            results = [done[j] for j in sorted(done)]
            print(
                f"hidden={'+'.join(r['hidden']) or 'none':30s} found={'+'.join(r['found']) or 'none':30s} "
                f"gap {r['gap_before']:7.2f} -> {r['gap_after']:6.2f}  {r['elapsed_s']:5.0f} s  "
                + " ".join(f"{k.split('.')[-1]}={v['fit']:.3g}/{v['truth']:.3g}" for k, v in r["param_errors"].items())
                + (f"  [seed {r['seed']} vs stored: {r['vs_stored']}]" if "vs_stored" in r else ""),
                flush=True,
            )
            if a.json:  # keep what is done if a later case fails
                with open(a.json, "w") as fh:
                    json.dump({"results": results, "partial": True, "args": vars(a)}, fh, indent=2, default=float)
    wall = time.perf_counter() - t0
    old: dict = {}
    rerun: list = []
    if a.merge:
        with open(a.merge) as fh:
            old = json.load(fh)
        rerun = [r["seed"] for r in results]
        new_by_seed = {r["seed"]: r for r in results}
        results = [new_by_seed.get(r["seed"], r) for r in old["results"]]
        results += [r for r in new_by_seed.values() if r["seed"] not in {q["seed"] for q in old["results"]}]
        wall += old.get("wall_s", 0.0)
        print(f"merged with {a.merge}: {len(rerun)} case(s) re-run, {len(results)} in all; wall time is the sum")
    labels = ["none"] + effs + ["multiple"]
    conf = {h: {lab: 0 for lab in labels} for h in ["none"] + effs}
    singles = [r for r in results if len(r["hidden"]) <= 1]
    for r in singles:
        h = r["hidden"][0] if r["hidden"] else "none"
        f = r["found"][0] if len(r["found"]) == 1 else ("none" if not r["found"] else "multiple")
        conf[h][f] += 1
    print("\nconfusion matrix (rows: hidden, columns: named; single-effect and none cases)")
    w = max(len(lab) for lab in labels) + 1
    print(" " * w + "".join(f"{lab[:10]:>11s}" for lab in labels))
    for h in conf:
        print(f"{h:{w}s}" + "".join(f"{conf[h][lab]:11d}" for lab in labels))
    one = [r for r in results if len(r["hidden"]) == 1]
    named = sum(r["found"] == r["hidden"] for r in one)
    perr = [v for r in one for v in r["param_errors"].values()]
    shrink = sum(r["gap_after"] <= 0.5 * r["gap_before"] for r in one)
    floor = sum(r["gap_after"] > 0.5 * r["gap_before"] and r["gap_before"] < 1.0 and r["gap_after"] <= 0.5 for r in one)
    none = [r for r in results if not r["hidden"]]
    two = [r for r in results if len(r["hidden"]) == 2]
    both = sum(set(r["hidden"]) <= set(r["found"]) for r in two)
    print(
        f"\none hidden: named exactly {named}/{len(one)} ({100 * named / max(len(one), 1):.0f} %); "
        f"parameters within 20 % or inside the reported range {sum(p['ok'] for p in perr)}/{len(perr)}; "
        f"gap shrinks by >= half {shrink}/{len(one)} (+{floor} with a baseline gap < 1 ending <= 0.5)"
    )
    # the criterion per case: the hidden effect named and all its parameters within 20 % or range
    whole = sum(r["found"] == r["hidden"] and all(v["ok"] for v in r["param_errors"].values()) for r in one)
    print(
        f"one hidden, named with every parameter within 20 % or inside the range: {whole}/{len(one)} "
        f"({100 * whole / max(len(one), 1):.0f} %)"
    )
    if perr:
        print(
            "parameter relative errors: median {:.3f}, max {:.3f}".format(
                float(np.median([p["rel_err"] for p in perr])), float(np.max([p["rel_err"] for p in perr]))
            )
        )
    if stored_by_seed:
        compared = [r for r in results if r.get("vs_stored", "not stored") != "not stored"]
        same = sum(r["vs_stored"] == "identical" for r in compared)
        near = sum(r["vs_stored"].startswith("same to 1e-8") for r in compared)
        print(
            f"{same}/{len(compared)} cases identical to the stored results ({a.compare}); {near} more with the "
            "same effects, fitted parameters and simulations and gaps equal to 1e-8 relative"
        )
    print(f"nothing hidden: concluded none {sum(not r['found'] for r in none)}/{len(none)}")
    print(
        f"two hidden: found both {both}/{len(two)}; gap shrinks by >= half "
        f"{sum(r['gap_after'] <= 0.5 * r['gap_before'] for r in two)}/{len(two)}"
    )
    ratios = [r["gap_after"] / r["gap_before"] for r in results if r["hidden"]]
    if ratios:
        print(f"gap ratio after/before (hidden cases): median {np.median(ratios):.3f}, max {np.max(ratios):.3f}")
    el = [r["elapsed_s"] for r in results]
    print(
        f"timing: {len(results)} cases, wall {wall:.0f} s, per case median {np.median(el):.0f} s, max "
        f"{np.max(el):.0f} s ({a.duration:g} s records, {a.workers} worker(s)"
        + (f", scheduler {a.scheduler})" if a.scheduler else ")")
    )
    timing = old.get("timing_full_workflow") if a.merge else None
    if a.timing_duration > 0:
        timing = time_full_workflow(a.seed + 999, a.timing_duration)
        print(
            f"whole workflow (CLI, {timing['duration_s']:g} s record, hidden {'+'.join(timing['hidden'])}, found "
            f"{timing['found']}): {timing['elapsed_s']:.0f} s, {timing['n_simulations']} simulations "
            f"(limit 600 s)"
        )
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(
                {
                    "results": results,
                    "confusion": conf,
                    "wall_s": wall,
                    "timing_full_workflow": timing,
                    "rerun_seeds": sorted(rerun),
                    "args": vars(a),
                },
                fh,
                indent=2,
                default=float,
            )


if __name__ == "__main__":
    main()

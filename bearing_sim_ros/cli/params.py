"""``bearing-sim params``: every model parameter with its default, unit, range and description."""

from __future__ import annotations

import argparse
import json

import yaml

from ..model.config import SimConfig, param_specs


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "params",
        help="list the model parameters (names shared by config files, --set and ROS)",
        description="List every model parameter: name, default, unit, allowed range, description.",
    )
    fmt = parser.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="as JSON")
    fmt.add_argument("--yaml", action="store_true", help="the defaults as a nested YAML config file")
    fmt.add_argument("--bearings", action="store_true", help="the bearing presets (geometry, Hertz constants) as YAML")
    fmt.add_argument("--greases", action="store_true", help="the greases (viscosities, grease-model c_b) as YAML")
    parser.set_defaults(func=run)


def defaults_yaml() -> str:
    """The default configuration as nested YAML, with a comment line of provenance."""
    header = "# bearing_sim_ros model defaults (bearing-sim params --yaml); names as for --set and ROS parameters\n"
    return header + yaml.safe_dump(SimConfig().to_nested(), sort_keys=False)


def bearings_yaml() -> str:
    """The bearing presets with their derived contact constants (steel, E = 208 GPa, nu = 0.3)."""
    from ..model.geometry import PRESETS, fault_frequencies
    from ..model.hertz import raceway_contacts, series_stiffness

    out = {}
    for name, g in PRESETS.items():
        inner, outer = raceway_contacts(g)
        ff = fault_frequencies(g, 1.0)
        out[name] = {
            "n_balls": g.n_balls,
            "ball_diameter_mm": round(g.ball_diameter_m * 1e3, 4),
            "pitch_diameter_mm": round(g.pitch_diameter_m * 1e3, 4),
            "contact_angle_deg": 0.0,
            "groove_ratio_inner": g.groove_ratio_inner,
            "groove_ratio_outer": g.groove_ratio_outer,
            "width_mm": round(g.width_m * 1e3, 3),
            "derived": {
                "k_inner_n_per_m1_5": float(f"{inner.stiffness:.4g}"),
                "k_outer_n_per_m1_5": float(f"{outer.stiffness:.4g}"),
                "k_series_n_per_m1_5": float(f"{series_stiffness(inner.stiffness, outer.stiffness):.4g}"),
                "bpfo_per_shaft_hz": round(ff.bpfo, 5),
                "bpfi_per_shaft_hz": round(ff.bpfi, 5),
                "bsf_per_shaft_hz": round(ff.bsf, 5),
                "ftf_per_shaft_hz": round(ff.ftf, 5),
            },
        }
    header = (
        "# bearing_sim_ros bearing presets (bearing-sim params --bearings); the source is "
        "bearing_sim_ros/model/geometry.py\n"
    )
    return header + yaml.safe_dump(out, sort_keys=False)


def greases_yaml() -> str:
    """The greases with their base-oil viscosities and the grease model's c_b at the paper's working points."""
    from ..model.constants import GRAVITY, PAPER_WORKING_POINTS
    from ..model.grease import GREASES, ball_raceway_damping, reference_load_n

    m_out = SimConfig()["structure.outer_mass_kg"]
    housing_weight = m_out * GRAVITY
    out = {}
    for name, g in GREASES.items():
        out[name] = {
            "title": g.title,
            "nu40_mm2_s": g.nu40_mm2_s,
            "nu100_mm2_s": g.nu100_mm2_s,
            "c_b_ns_per_m": {
                f"{load:g}N_{rpm:g}rpm": round(
                    ball_raceway_damping(name, rpm, load + housing_weight, 40.0, reference_load_n(m_out)), 2
                )
                for load, rpm in PAPER_WORKING_POINTS
            },
        }
    header = (
        "# bearing_sim_ros greases (bearing-sim params --greases); the source is "
        "bearing_sim_ros/model/grease.py; c_b at 40 degC\n"
    )
    return header + yaml.safe_dump(out, sort_keys=False)


def run(args: argparse.Namespace) -> int:
    specs = param_specs()
    if args.yaml:
        print(defaults_yaml(), end="")
        return 0
    if args.bearings:
        print(bearings_yaml(), end="")
        return 0
    if args.greases:
        print(greases_yaml(), end="")
        return 0
    rows = [
        {
            "name": s.name,
            "default": s.default,
            "unit": s.unit,
            "allowed": s.range_text(),
            "runtime": s.runtime,
            "description": s.description,
        }
        for s in specs.values()
    ]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        flag = "*" if r["runtime"] else " "
        print(f"{r['name']:<{width}} {flag} {str(r['default']):>10}  {r['allowed']:<28} {r['description']}")
    print("\n* = may change while running (simulator.update, ROS parameter service)")
    return 0

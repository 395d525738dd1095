"""``ftrobot design``: Jacobian + column order -> DH table, K, URDF."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot import validate

from .common import add_options


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "design",
        help="synthesize a robot from a Jacobian and a column order",
        description=(
            "Synthesize joint axes and a standard DH table (Table I's layout) from a "
            "6 x n Jacobian in a column order; print K and the Eq. (4) bound; write a URDF."
        ),
    )
    add_options(p, jacobian="'paper' (Eq. (6)), or a .csv / .npy file (default: paper)")
    p.add_argument(
        "--order", default=None, help="column order, e.g. 7642315 for Robot 2 (default: identity)"
    )
    p.add_argument("--urdf", default=None, metavar="OUT", help="write the URDF here")
    p.add_argument(
        "--name",
        type=validate.identifier_arg(),
        default=None,
        help="robot name in the URDF (default: file stem)",
    )
    add_options(p, json="write the design as JSON ('-': stdout)")
    p.add_argument("--dh-csv", default=None, metavar="OUT", help="write the DH table as CSV")
    p.add_argument(
        "--best",
        default=None,
        metavar="STORE",
        help="the Pareto front of a sweep store with full measures: print it and, with "
        "--urdf DIR, write each front design's URDF and DH table into DIR (--jacobian: the "
        "sweep's)",
    )
    p.set_defaults(run=run)


def design_json(syn: Any) -> dict[str, Any]:
    """The stable JSON form of a design (documented in docs/cli.md)."""
    from ftrobot.jacobian.fault_tolerance import fault_tolerance

    built = fault_tolerance(syn.jacobian)
    requested = fault_tolerance(syn.jacobian_requested)
    return {
        "order": syn.order_string,
        "k_design": built.k,
        "k_bound": built.bound,
        "k_requested": requested.k,
        "worst_joint": built.worst_joint,
        "projection_change": syn.projection_change,
        "dh": syn.dh.to_json_rows(),
        "jacobian": syn.jacobian.tolist(),
    }


def run(args: argparse.Namespace) -> int:
    from ftrobot.design.synthesis import synthesize
    from ftrobot.design.urdf_export import write_urdf
    from ftrobot.exceptions import OptionValueError
    from ftrobot.jacobian.fault_tolerance import fault_tolerance
    from ftrobot.jacobian.files import load_jacobian

    from .common import check_paths, jacobian_file, write_json, write_text, wrote

    inputs = {"--jacobian": jacobian_file(args.jacobian)}
    if args.best is not None:  # --urdf is the folder of the front's URDFs, new or not
        inputs |= {"--best": args.best}
        check_paths({"--json": args.json}, inputs, folders={"--urdf": (args.urdf, [])})
        return _best(args, load_jacobian(args.jacobian))
    outputs = {"--urdf": args.urdf, "--json": args.json, "--dh-csv": args.dh_csv}
    check_paths(outputs, inputs)
    if args.urdf and args.name is None:
        from pathlib import Path

        stem = Path(args.urdf).stem
        try:
            validate.identifier(stem, "--name")
        except OptionValueError as e:
            raise OptionValueError(
                "--name", stem, f"(by default the --urdf file's stem) {e.requirement}"
            ) from e
    syn = synthesize(load_jacobian(args.jacobian), args.order)
    built = fault_tolerance(syn.jacobian)
    requested = fault_tolerance(syn.jacobian_requested)
    print(f"Design from {args.jacobian} Jacobian, column order {syn.order_string}")
    print(syn.dh.format())
    print(f"K of the Jacobian as given (Eq. 3):   {requested.k:.4f}")
    if syn.projection_change > 0:
        print(
            f"K of the realizable Jacobian built:   {built.k:.4f}  "
            f"(projection changed entries by up to {syn.projection_change:.4f})"
        )
    print(f"Eq. (4) bound sigma*sqrt((n-m)/n):     {built.bound:.4f}")
    print(f"critical joint (worst failure):       {built.worst_joint}")
    if args.urdf:
        path = write_urdf(syn.dh, args.urdf, name=args.name)
        print(f"wrote {path}")
    if args.dh_csv:
        write_text(args.dh_csv, syn.dh.to_csv())
        wrote(args.dh_csv)
    if args.json:
        write_json(args.json, design_json(syn))
    return 0


def _best(args: argparse.Namespace, jacobian: Any) -> int:
    """``--best STORE``: the front designs' DH tables and URDFs, the recommended arm named."""
    from pathlib import Path

    from ftrobot.exceptions import InvalidOptionError
    from ftrobot.sweep.certificate import store_certificate
    from ftrobot.sweep.pareto import front_table, pareto_front, write_front
    from ftrobot.sweep.report import named_designs
    from ftrobot.sweep.store import SweepStore

    from .common import write_json

    if args.order is not None or args.dh_csv is not None or args.name is not None:
        raise InvalidOptionError(
            "--best writes every front design: drop --order, --dh-csv and --name "
            "(--urdf names the folder)"
        )
    with SweepStore.read(args.best) as store:
        designs, meta = store.designs(), store.meta
    pareto_front(designs, args.best)  # no full measures: StoreError, exit 2
    cert = store_certificate(designs, meta)
    print(front_table(designs, args.best, named_designs(meta.get("params", {})), cert))
    if args.urdf is None and args.json is None:
        return 0
    folder = Path(args.urdf) if args.urdf else None
    if folder is None:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="ftrobot-front-") as tmp:
            records = write_front(designs, meta, jacobian, tmp, args.best, cert)
        for r in records:
            r["urdf"] = r["dh_csv"] = None
    else:
        records = write_front(designs, meta, jacobian, folder, args.best, cert)
        for r in records:
            mark = "  (recommended)" if r["recommended"] else ""
            print(f"wrote {r['urdf']} and {r['dh_csv']}{mark}")
    if args.json:
        write_json(args.json, records)
    return 0

"""Numbers unchanged, bit for bit: the restructure's acceptance check.

Runs, through the CLI (whose commands, options and JSON keys are the stable
interface), the reference set of issue 10:

* ``ftrobot analyze`` of robot1, robot2, pa10 and panda at 20,000 samples, seed 3;
* a 24-order ``ftrobot sweep`` (R_max, DH and K of each design);
* ``ftrobot compare robot1 pa10 xarm7``.

``--record`` writes their JSON, with timing fields removed, to
``reproduce/numbers/``, first printing every value that changes against the
files it replaces (for the commit message of a deliberate change); without
it the same runs are compared against those files, value for value (floats
compared exactly), and every difference is printed. Keys that exist only
after the change (a new measure) are listed but are not differences: what is
checked is that every stored number is still there with the same value. Exit
status 0 when everything is identical, 1 otherwise.

    python reproduce/numbers_unchanged.py --record   # before a change
    python reproduce/numbers_unchanged.py            # after it
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from ftrobot.cli import main

HERE = Path(__file__).resolve().parent
STORED = HERE / "numbers"

#: Keys whose values are wall times or paths (they may change from run to run).
VOLATILE = {"seconds", "reach_seconds", "elapsed_s", "seconds_per_design", "store", "urdf"}

#: 24 column orders spread over the 5040 (every 210th in lexicographic order).
ORDERS = ",".join("".join(map(str, p)) for p in list(itertools.permutations(range(1, 8)))[::210])


def runs(work: Path) -> dict[str, list[str]]:
    """Name -> CLI argv (each writes ``work/<name>.json``)."""
    out: dict[str, list[str]] = {}
    for robot in ("robot1", "robot2", "pa10", "panda"):
        out[f"analyze_{robot}"] = [
            "analyze",
            robot,
            "--samples",
            "20000",
            "--seed",
            "3",
            "--store",
            str(work / f"store_{robot}"),
            "--no-progress",
        ]
    out["sweep24"] = [
        "sweep",
        "--orders",
        ORDERS,
        "--store",
        str(work / "sweep.sqlite"),
        "--workers",
        "2",
        "--no-progress",
    ]
    out["compare"] = ["compare", "robot1", "pa10", "xarm7", "--no-progress"]
    for name, argv in out.items():
        argv += ["--json", str(work / f"{name}.json")]
    return out


def scrub(value: Any) -> Any:
    """``value`` without its volatile keys."""
    if isinstance(value, dict):
        return {k: scrub(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [scrub(v) for v in value]
    return value


def added(old: Any, new: Any, where: str = "") -> list[str]:
    """The keys of ``new`` that ``old`` does not have."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = [f"{where}/{k}" for k in sorted(new.keys() - old.keys())]
        for k in old.keys() & new.keys():
            out += added(old[k], new[k], f"{where}/{k}")
        return out
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        return [
            x
            for i, (a, b) in enumerate(zip(old, new, strict=True))
            for x in added(a, b, f"{where}[{i}]")
        ]
    return []


def differences(old: Any, new: Any, where: str = "") -> list[str]:
    """Every place where ``old`` and ``new`` differ (floats exactly; new keys aside)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = [f"{where}/{k}: only before" for k in old.keys() - new.keys()]
        for k in old.keys() & new.keys():
            out += differences(old[k], new[k], f"{where}/{k}")
        return out
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return [f"{where}: {len(old)} items before, {len(new)} after"]
        out = []
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            out += differences(a, b, f"{where}[{i}]")
        return out
    if old != new and not (old != old and new != new):  # NaN equals NaN here
        return [f"{where}: {old!r} before, {new!r} after"]
    return []


def run_all(only: list[str] | None) -> dict[str, Any]:
    """Run the reference set; name -> scrubbed JSON."""
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, argv in runs(work).items():
            if only and name not in only:
                continue
            print(f"== {name}: ftrobot {' '.join(argv)}", flush=True)
            status = main(argv)
            if status != 0:
                raise SystemExit(f"{name} exited with {status}")
            results[name] = scrub(json.loads((work / f"{name}.json").read_text()))
    return results


def cli(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="store the numbers")
    parser.add_argument("--only", action="append", help="run only this name (repeatable)")
    args = parser.parse_args(argv)
    results = run_all(args.only)
    if args.record:
        STORED.mkdir(exist_ok=True)
        for name, data in results.items():
            before = STORED / f"{name}.json"
            if before.exists():  # say what the new record changes
                diff = differences(json.loads(before.read_text()), json.loads(json.dumps(data)))
                print(f"{name}: {len(diff)} values change")
                for line in diff:
                    print(f"  {line}")
            (STORED / f"{name}.json").write_text(json.dumps(data, indent=1, sort_keys=True))
        print(f"recorded {len(results)} runs in {STORED}")
        return 0
    bad = 0
    for name, data in results.items():
        old = json.loads((STORED / f"{name}.json").read_text())
        new = json.loads(json.dumps(data))
        diff = differences(old, new)
        print(f"{name}: {'identical' if not diff else f'{len(diff)} differences'}")
        extra = added(old, new)
        if extra:
            print(f"  new keys (not compared): {', '.join(sorted(set(extra))[:8])}")
        for line in diff[:20]:
            print(f"  {line}")
        bad += bool(diff)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(cli())

"""Flat summaries of a benchmark folder's unit files: one row per unit, written as JSON.

    python -m benchmarks.summarize offroad [--results benchmarks/results/offroad] [--out FILE] [--force]

offroad: the units of `python -m offroad_sim.benchmark premise` and `context` (the `run` units have their
own summary, `python -m offroad_sim.benchmark report --json`). `{"premise": [...], "context": [...]}`:
- premise, one row per source and preset: episodes, success rate and its 95% Wilson interval, mean |roll|,
  |pitch| (degrees) and episode time (s), and the count of each outcome any unit saw (0 where none);
- context, one row per target and context seed: the target (terrain, fixed friction or none for the
  preset's draw), the budget, the transitions and trials used, and per source its model error, weight and
  the weight's interval (`weight_<source>`, `..._low`, `..._high`).
Rows are sorted by file name; the output (default RESULTS/summary.json) is refused if it exists, unless
--force.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from runkit.cli import ArgumentParser, check_input_dir, check_output_file
from runkit.errors import UsageError, fail
from runkit.runs import write_json

Row = dict[str, Any]


def premise_row(unit: dict[str, Any], outcomes: list[str]) -> Row:
    """One premise unit (a source on a preset) as a flat row, with a count for each of `outcomes`."""
    summary = unit["summary"]
    low, high = summary["success_ci95"]
    row: Row = {"source": Path(unit["source"]).name, "terrain": unit["terrain"], "episodes": summary["episodes"],
                "success_rate": summary["success_rate"], "success_low": low, "success_high": high,
                "roll_mean_deg": summary["roll_mean"], "pitch_mean_deg": summary["pitch_mean"],
                "time_mean_s": summary["time_mean"]}  # fmt: skip
    row.update({f"outcome_{name}": summary["outcomes"].get(name, 0) for name in outcomes})
    return row


def context_row(unit: dict[str, Any]) -> Row:
    """One context unit (a context seed on a target) as a flat row."""
    row: Row = {"terrain": unit["terrain"], "friction": unit["friction"], "seed": unit["seed"],
                **{f"budget_{key}": value for key, value in unit["budget"].items()},
                "transitions": unit["transitions"], "trials": unit["trials"], "width": unit["width"]}  # fmt: skip
    per_source = zip(unit["sources"], unit["errors"], unit["weights"], unit["interval"], strict=True)
    for name, error, weight, (low, high) in per_source:
        row.update({f"error_{name}": error, f"weight_{name}": weight,
                    f"weight_{name}_low": low, f"weight_{name}_high": high})  # fmt: skip
    return row


def read_units(folder: Path) -> list[dict[str, Any]]:
    """Every `*.json` unit in `folder` (none when it does not exist), by file name; UsageError for a bad file."""
    units = []
    for path in sorted(folder.glob("*.json")):
        try:
            units.append(json.loads(path.read_text()))
        except (OSError, ValueError) as exc:
            raise UsageError(f"cannot read the unit file {path}: {exc}") from None
    return units


def summarize_offroad(results: Path) -> dict[str, list[Row]]:
    """The premise and context rows of an offroad_sim.benchmark folder (UsageError when it holds neither, or a
    unit lacks a field or its per-source lists differ in length)."""
    premise, context = read_units(results / "premise"), read_units(results / "context")
    if not premise and not context:
        raise UsageError(f"--results {results}: no unit files in premise/ or context/")
    try:
        outcomes = sorted({name for unit in premise for name in unit["summary"]["outcomes"]})
        return {"premise": [premise_row(u, outcomes) for u in premise], "context": [context_row(u) for u in context]}
    except (KeyError, TypeError, ValueError) as exc:
        raise UsageError(f"--results {results}: a unit file is not a unit of this benchmark ({exc!r})") from None


SUMMARIES = {"offroad": (summarize_offroad, Path("benchmarks/results/offroad"))}
"""Benchmark name -> (its summary function, its default results folder)."""


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m benchmarks.summarize", description=__doc__)
    parser.add_argument("benchmark", choices=sorted(SUMMARIES), help="which benchmark's units")
    parser.add_argument("--results", type=Path, default=None,
                        help="its results folder (default benchmarks/results/BENCHMARK)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="output JSON (default RESULTS/summary.json)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    summarize, default_results = SUMMARIES[args.benchmark]
    results = args.results or default_results
    out = args.out or results / "summary.json"
    try:
        check_input_dir(results, "--results")
        check_output_file(out, "--out", args.force, suffixes=(".json",))
        summary = summarize(results)
    except UsageError as err:
        fail(str(err))
    write_json(out, summary)
    print(f"{out}: " + ", ".join(f"{len(rows)} {name} rows" for name, rows in summary.items()))


if __name__ == "__main__":
    main()

"""The off-road held-out benchmark: premise, context studies, the adaptation units, summary and report.

    python -m offroad_sim.benchmark premise [--episodes 200]           # each source on every preset
    python -m offroad_sim.benchmark context [--seeds 0 ... 9]          # weights vs friction on rock
    python -m offroad_sim.benchmark context-bias [--seeds 0 ... 9]     # each stopping rule vs 1280 trials
    python -m offroad_sim.benchmark run [--targets ...] [--methods ...] [--pipeline-seeds ...] [--source-seeds ...]
    python -m offroad_sim.benchmark summary                            # <out>/summary.json: one row per unit
    python -m offroad_sim.benchmark report [--markdown F] [--plot P] [--source-seeds K]  # tables, verdicts; sweep
    python -m offroad_sim.benchmark compare-runs --a RUN... --b RUN... [--method CARoL]  # B - A by seed

`run` computes the plan's units (offroad_sim.adaptation.protocol.plan: one (target, source seed, pipeline
seed, method) each, the most decisive first) that have no file yet under --out (default
benchmarks/results/offroad), each written atomically as <target>/sources<k>/parts/seed<s>/<method>.json when
it ends, and then writes <out>/summary.json; the filters keep the plan's order. Targets: the rock field at
its preset's draw (rock-field) and at fixed frictions 0.45-0.85; source seeds 0 (policies/concrete,
policies/grass) and 1 (policies/concrete-seed1, policies/grass-seed1), transition models fit on each source's
own terrain; methods SK concrete, SK grass, PD, CARoL, CARoL+, LfS, LfS x10 (the sources' PPO recipe),
fixed w=0.0 ... fixed w=1.0 (the sweep) and ceiling (policies/ceiling). From Python:
offroad_sim.adaptation.heldout (run_plan, write_summary), offroad_sim.adaptation.claims, and
offroad_sim.adaptation.benchmark (premise, context_study, context_bias).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from offroad_sim.adaptation.benchmark import CONTEXT_FRICTIONS, check_sources_record
from offroad_sim.adaptation.run import DEFAULT_SOURCES
from offroad_sim.cli.common import (
    FRICTION,
    add_context_budget_arguments,
    add_sweep_arguments,
    check_context_budget,
    check_source_folders,
)
from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_int
from runkit.errors import UsageError, fail
from runkit.provenance import repo_relative
from runkit.runs import check_unpacked

RESULTS = Path("benchmarks/results/offroad")
"""The benchmark folder of `run`, `summary`, `report` and `context-bias`."""
COMMANDS = {
    "premise": "each source on every preset: success, |roll| + |pitch| with 95%% CIs",
    "context": "similarity weights on rock at fixed frictions and on the field, over context seeds",
    "context-bias": "each context stopping rule's weights against a 1280-trial reference on three targets",
    "run": "the held-out adaptation units not yet computed, the most decisive first (resumable)",
    "summary": "<out>/summary.json: one row per finished unit",
    "report": "per target: every method, the claims with Student-t intervals and verdicts",
    "compare-runs": "a method of one set of adapt runs against one of another, paired by pipeline seed",
}


def build_parser() -> argparse.ArgumentParser:
    from offroad_sim.adaptation.protocol import PIPELINE_SEEDS, SOURCE_SEEDS, TARGETS

    parser = ArgumentParser(prog="python -m offroad_sim.benchmark", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    subs = {name: sub.add_parser(name, help=text, description=text) for name, text in COMMANDS.items()}
    shipped = " ".join(map(repo_relative, DEFAULT_SOURCES))
    for name in ("premise", "context"):
        subs[name].add_argument("--out", type=Path, default=Path("runs/benchmark"), help="benchmark folder")
        subs[name].add_argument("--sources", nargs="+", type=Path, default=None,
                                help=f"source folders (default: {shipped})")  # fmt: skip
    for name in ("context-bias", "run", "summary", "report"):
        subs[name].add_argument("--out", type=Path, default=RESULTS, help="benchmark folder")
    for name in ("premise", "context", "context-bias", "run"):
        add_sweep_arguments(subs[name], "worker processes")
    subs["premise"].add_argument("--episodes", type=positive_int, default=200, help="episodes per source and preset")
    subs["context"].add_argument(
        "--frictions", nargs="+", type=FRICTION, default=list(CONTEXT_FRICTIONS), help="fixed rock frictions"
    )
    for name in ("context", "context-bias"):
        subs[name].add_argument("--seeds", nargs="+", type=nonnegative_int, default=list(range(10)),
                                help="context seeds")  # fmt: skip
    subs["context-bias"].add_argument("--source-seed", type=int, choices=sorted(SOURCE_SEEDS), default=0,
                                      help="the source pair's training seed")  # fmt: skip
    subs["context"].add_argument("--source-seed", type=int, choices=sorted(SOURCE_SEEDS), default=None,
                                 help="instead of --sources: the held-out benchmark's source pair of this "
                                      "training seed, its source-only transition models (<out>/context-sources<K>)",
                                 )  # fmt: skip
    add_context_budget_arguments(subs["context"])
    run = subs["run"]
    run.add_argument("--targets", nargs="+", choices=list(TARGETS), default=None, help="targets (default: all)")
    run.add_argument("--methods", nargs="+", default=None, help="methods (default: all)")
    run.add_argument("--pipeline-seeds", nargs="+", type=nonnegative_int, default=None,
                     help=f"pipeline seeds (default: the plan's, {PIPELINE_SEEDS[0]}-{PIPELINE_SEEDS[-1]})",
                     )  # fmt: skip
    run.add_argument("--source-seeds", nargs="+", type=int, choices=sorted(SOURCE_SEEDS), default=None,
                     help="source seeds (default: all)")  # fmt: skip
    for name in ("summary", "report"):
        subs[name].add_argument("--force", action="store_true", help="overwrite an existing output file")
    subs["summary"].add_argument("--json", type=Path, default=None, help="output (default: <out>/summary.json)")
    subs["report"].add_argument("--markdown", type=Path, default=None, help="also write the report here")
    subs["report"].add_argument("--source-seeds", nargs="+", type=int, choices=sorted(SOURCE_SEEDS), default=None,
                                help="only the pairs of these source seeds (default: all)")  # fmt: skip
    subs["report"].add_argument("--plot", type=Path, default=None,
                                help="also draw the weight sweep here (PNG): success against the fixed weight, "
                                     "one line per target, CARoL's weight starred, the ceiling dashed")  # fmt: skip
    cmp_ = subs["compare-runs"]
    for flag in ("--a", "--b"):
        cmp_.add_argument(flag, nargs="+", type=Path, required=True, help="finished adapt run folders (results.json)")
    cmp_.add_argument("--method", default="CARoL", help="the method of --a (and of --b without --method-b)")
    cmp_.add_argument("--method-b", default=None, help="the method of --b (default: --method)")
    cmp_.add_argument("--labels", nargs=2, default=["A", "B"], metavar=("A", "B"), help="names of the two sets")
    cmp_.add_argument("--json", type=Path, default=None, help="also write the rows and claims here")
    cmp_.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    return parser


def selected_units(args: argparse.Namespace) -> list:
    """The plan's units that pass `run`'s filters, in the plan's order; UsageError for an unknown method."""
    from offroad_sim.adaptation.protocol import plan

    units = plan()
    known = {u[3] for u in units}
    unknown = sorted(set(args.methods or []) - known)
    if unknown:
        raise UsageError(f"--methods: unknown {', '.join(unknown)}; choose from: {', '.join(sorted(known))}")
    keep = (args.targets, args.source_seeds, args.pipeline_seeds, args.methods)
    return [u for u in units if all(k is None or v in k for v, k in zip((u[0], u[1], u[2], u[3]), keep, strict=True))]


def run_heldout(args: argparse.Namespace, sweep: dict[str, Any]) -> None:
    """`run`: the selected units, a line per finished unit, then the summary."""
    import time

    from offroad_sim.adaptation.heldout import run_plan, write_summary

    units = selected_units(args)
    started = time.perf_counter()

    def done(unit) -> None:
        print(f"done {unit[0]} sources{unit[1]} seed{unit[2]} {unit[3]} ({time.perf_counter() - started:.0f} s)",
              flush=True)  # fmt: skip

    count = run_plan(args.out, units, on_done=done, **sweep)
    print(f"{count} units computed; summary: {write_summary(args.out)}")


def report_rows(out: Path, source_seeds: list[int] | None) -> tuple[list, list[str]]:
    """(summary rows of benchmark folder `out`, of `source_seeds` only when given; the targets they cover, in
    the protocol's order); UsageError when there are none."""
    from offroad_sim.adaptation.heldout import summary_rows
    from offroad_sim.adaptation.protocol import TARGETS

    rows = [r for r in summary_rows(out) if source_seeds is None or r["source_seed"] in source_seeds]
    present = [t for t in TARGETS if any(r["target"] == t for r in rows)]
    if not present:
        which = "" if source_seeds is None else f" of --source-seeds {' '.join(map(str, source_seeds))}"
        raise UsageError(f"--out {out}: no finished units{which} (python -m offroad_sim.benchmark run)")
    return rows, present


def report_text(out: Path, rows: list, targets: list[str]) -> str:
    """The Markdown report of `rows` on `targets` (the LfS x10 curves read from benchmark folder `out`)."""
    from offroad_sim.adaptation.claims import context_markdown, markdown, sweep_markdown
    from offroad_sim.adaptation.heldout import lfs_curves

    tables = [markdown(rows, t, lfs_curves(out, t)) for t in targets]
    return "\n\n".join(["# Off-road held-out benchmark", context_markdown(rows), sweep_markdown(rows, targets),
                        *tables])  # fmt: skip


def run_command(args: argparse.Namespace) -> None:
    """The work of `args.command`, with its output files checked before any work."""
    from offroad_sim.adaptation import benchmark

    sweep: dict[str, Any] = {"workers": getattr(args, "workers", 1), "backend": getattr(args, "backend", "local"),
             "address": getattr(args, "address", None)}  # fmt: skip
    if args.command == "premise":
        print(benchmark.premise(args.out, args.sources, args.episodes, **sweep))
    elif args.command == "context":
        from offroad_sim.adaptation.protocol import SOURCE_SEEDS

        budget = (args.trials, args.max_trials, args.width)
        if args.source_seed is None:
            print(benchmark.context_study(args.out, args.sources, args.frictions, args.seeds, budget, **sweep))
        else:
            pairs, name = SOURCE_SEEDS[args.source_seed], f"context-sources{args.source_seed}"
            print(benchmark.context_study(args.out, pairs, args.frictions, args.seeds, budget, **sweep, name=name))
    elif args.command == "context-bias":
        from offroad_sim.adaptation.protocol import SOURCE_SEEDS

        print(benchmark.context_bias(args.out, SOURCE_SEEDS[args.source_seed], args.seeds, **sweep))
    elif args.command == "run":
        run_heldout(args, sweep)
    elif args.command == "compare-runs":
        from offroad_sim.adaptation.compare_runs import compare_runs, markdown
        from runkit.runs import write_strict_json

        if args.json is not None:
            check_output_file(args.json, "--json", args.force)
        result = compare_runs(args.a, args.b, args.method, args.method_b or args.method, tuple(args.labels))
        print(markdown(result))
        if args.json is not None:
            write_strict_json(args.json, result)
    elif args.command == "summary":
        from offroad_sim.adaptation.heldout import write_summary

        check_output_file(args.json or args.out / "summary.json", "--json", True)
        print(write_summary(args.out, args.json))
    else:
        if args.markdown is not None:
            check_output_file(args.markdown, "--markdown", args.force)
        if args.plot is not None:
            check_output_file(args.plot, "--plot", args.force, (".png",))
        rows, targets = report_rows(args.out, args.source_seeds)
        if args.plot is not None:
            from offroad_sim.adaptation.sweep_plot import plot_sweep

            try:
                print(f"sweep figure: {plot_sweep(rows, targets, args.plot)}")
            except ValueError as error:
                raise UsageError(f"--plot {args.plot}: {error}") from None
        text = report_text(args.out, rows, targets)
        print(text)
        if args.markdown is not None:
            args.markdown.write_text(text + "\n")


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "context":
            check_context_budget(args)
            if args.source_seed is not None and args.sources is not None:
                raise UsageError("--source-seed names the sources: leave out --sources")
        if args.command in ("premise", "context") and args.sources is None:
            args.sources = list(DEFAULT_SOURCES)
        if args.command == "premise" or (args.command == "context" and args.source_seed is None):
            check_source_folders(args.sources)
            check_sources_record(args.out, args.sources, write=True)
        if getattr(args, "out", None) is not None:
            check_unpacked(args.out)
        run_command(args)
    except UsageError as err:
        fail(str(err))


if __name__ == "__main__":
    main()

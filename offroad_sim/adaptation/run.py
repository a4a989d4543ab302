"""One adaptation run: every pipeline seed of `AdaptConfig` as a task of runkit.sweep, and the run folder's files.

    from offroad_sim.adaptation.config import AdaptConfig
    from offroad_sim.adaptation.run import adapt

    runs = adapt(AdaptConfig(target="rock"), seeds=[0, 1])   # what `python -m offroad_sim.adapt --seeds 0 1` does

The run folder (default runs/adapt-<target>) receives config.json, weights.json, results.json, episodes.csv,
summary.md, curves.png and models/<method>-seed<k>.zip; each finished unit is kept at once in parts/seed<k>/,
so `adapt(..., resume=True)` continues a stopped run to the same numbers.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.constants import POLICIES_DIR
from runkit.atomic import atomic_write
from runkit.provenance import git_commit, versions
from runkit.runs import prepare_output_dir, write_json, write_strict_json

if TYPE_CHECKING:
    from offroad_sim.adaptation.pipeline import SeedResult
    from offroad_sim.viz import EpisodeRecorder

DEFAULT_SOURCES = (POLICIES_DIR / "concrete", POLICIES_DIR / "grass")
"""The shipped sources every adaptation command starts from."""
DEFAULT_CONFIG = AdaptConfig()
SeedTask = tuple[AdaptConfig, list[Path], int, Path, bool, "EpisodeRecorder | None"]
"""A seed's task: config, source folders, pipeline seed, run folder, progress bars?, recorder (in-process only)."""


def default_out(cfg: AdaptConfig) -> Path:
    """A run's default folder, runs/adapt-<target>."""
    return Path("runs") / f"adapt-{cfg.target}"


def seed_pipeline(task: SeedTask) -> SeedResult:
    """A runkit.sweep task: pipeline seed `seed`'s whole pipeline in run folder `out` (the finished units in
    out/parts are kept, the others computed and stored there); returns its results. A `recorder` only where
    the task runs in this process."""
    cfg, folders, seed, out, progress, recorder = task
    import torch

    from offroad_sim.adaptation.pipeline import PartStore, run_pipeline
    from offroad_sim.sources.loading import load_sources

    torch.set_num_threads(1)
    sources = load_sources(folders)
    return run_pipeline(cfg, sources, seed, PartStore(out / "parts"), out / "models", progress, recorder)


def write_config(out: Path, cfg: AdaptConfig, sources: Sequence[Path], seeds: Sequence[int], command: str,
                 args: dict[str, Any] | None) -> None:  # fmt: skip
    """A new run's config.json: its command, the command line's values `args` (what --resume reads back; None
    for a run started from Python), the config, sources, seeds and provenance."""
    record = {"command": command, **({"args": args} if args is not None else {}), "config": dataclasses.asdict(cfg),
              "sources": [str(p) for p in sources], "seeds": list(seeds), "versions": versions(),
              "git_commit": git_commit()}  # fmt: skip
    write_json(out / "config.json", record)


def write_outputs(out: Path, cfg: AdaptConfig, names: list[str], runs: list[SeedResult], wall_s: float) -> str:
    """weights.json, episodes.csv, results.json, curves.png and summary.md of a finished run; returns the summary."""
    from offroad_sim.adaptation.report import plot_curves, run_title, summary_markdown, write_episodes_csv

    weights = [
        {
            "seed": r.seed,
            "sources": names,
            "errors": r.context.errors.tolist(),
            "weights": r.context.weights.tolist(),
            "carol_weights": r.weights.tolist(),
            "context_transitions": r.context.transitions,
        }
        for r in runs
    ]
    write_json(out / "weights.json", weights)  # fmt: skip
    write_episodes_csv(out / "episodes.csv", runs)
    compute = sum(r.timings["total_s"] for r in runs)
    write_strict_json(out / "results.json", [{"seed": r.seed, "summary": r.summary, "curves": r.curves,
                                              "timings": r.timings} for r in runs]
                      + [{"wall_time_s": wall_s, "compute_time_s": compute}])  # fmt: skip
    plot_curves(out / "curves.png", runs, run_title(cfg))
    summary = summary_markdown(cfg, json.loads((out / "config.json").read_text())["command"], names, runs)
    atomic_write(out / "summary.md", lambda f: f.write(summary.encode()))
    return summary


def adapt(
    cfg: AdaptConfig = DEFAULT_CONFIG,
    sources: Sequence[Path] = DEFAULT_SOURCES,
    seeds: Sequence[int] = (0,),
    out: Path | None = None,
    *,
    resume: bool = False,
    force: bool = False,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
    rerun: str | None = None,
    command: str | None = None,
    args: dict[str, Any] | None = None,
    on_seed: Callable[[SeedResult], None] | None = None,
) -> list[SeedResult]:
    """Adapt `sources` to cfg.target for every pipeline seed in run folder `out` (default runs/adapt-<target>;
    a new run's must be empty or absent unless `force`; `resume`: keep its finished parts) and write its files;
    returns the seeds' results. Seeds run in `workers` processes (default one per core; 1 with `rerun`, a Rerun PATH.rrd
    or 'spawn' recorded in this process), or as Ray tasks with backend 'ray'. `command` and `args` go to a new
    run's config.json; `on_seed(result)` runs as each seed ends. UsageError on bad sources, before any work;
    runkit.interrupts.Interrupted on a stop."""
    from offroad_sim.sources.loading import load_sources
    from offroad_sim.training.config import default_n_envs
    from runkit.interrupts import StopSignals
    from runkit.sweep import run_tasks

    folders, out = list(sources), default_out(cfg) if out is None else out
    names = [s.name for s in load_sources(folders)]
    started = time.perf_counter()
    if not resume:
        prepare_output_dir(out, force)
        write_config(out, cfg, folders, seeds, command or f"offroad_sim.adaptation.run.adapt({cfg})", args)
    (out / "models").mkdir(exist_ok=True)
    workers = workers or (1 if rerun is not None else default_n_envs())
    in_process = backend == "local" and (workers == 1 or len(seeds) == 1)  # as run_tasks runs them
    recorder = None if rerun is None else _recorder(rerun, cfg)
    tasks = [(cfg, folders, seed, out, in_process and progress, recorder) for seed in seeds]
    try:
        with StopSignals(deferred=False):
            on_done = None if on_seed is None else (lambda index, result: on_seed(result))
            runs = run_tasks(seed_pipeline, tasks, workers, on_done, backend, address)
        summary = write_outputs(out, cfg, names, runs, time.perf_counter() - started)
        if recorder is not None:
            recorder.log_table(summary)
    finally:
        if recorder is not None:
            recorder.close()  # keep a readable .rrd (footer), also when the run stops or fails
    if recorder is not None and recorder.path is not None:
        print(f"recording: {recorder.path} (open with `rerun {recorder.path}`)")
    return runs


def _recorder(rerun: str, cfg: AdaptConfig) -> EpisodeRecorder:
    from offroad_sim.viz import EpisodeRecorder

    return EpisodeRecorder(rerun, name=f"adapt-{cfg.target}")

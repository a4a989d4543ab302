"""Tables and plots of adaptation results: Markdown summary, per-episode CSV, learning curves PNG."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.pipeline import SeedResult
from offroad_sim.episodes import EpisodeResult, summarise

METHOD_NOTES = {
    "CARoL": "the sources distilled with the context's similarity weights (Algorithm 1, no RL loss); with "
    "--quality-eta, the weights tilted by each source's success in its quality trials (CARoL weight).",
    "CARoL+": "CARoL with the PPO loss added.",
    "PD": "policy distillation with equal weights on all sources (no context).",
    "LfS": "learning from scratch: PPO with the sources' recipe on the target architecture, no sources, the same "
    "budget of episodes.",
    "ceiling": "a PPO policy trained on the target's training pool with the sources' recipe and budget.",
}
"""One line per adaptation method (offroad_sim.adaptation.methods), for the summary's legend."""


def method_note(name: str) -> str:
    """What method or source row `name` of the comparison table is, in one line."""
    if name.startswith("SK "):
        return f"the {name[3:]} source policy as it is, no adaptation (source knowledge)."
    if name.startswith("LfS x"):
        return f"LfS with {name[5:]} times the budget."
    if name.startswith("fixed w="):
        return f"Algorithm 1 with the first source's weight fixed at {name[8:]} (the second gets the rest)."
    return METHOD_NOTES[name]


def methods_legend(names: list[str]) -> str:
    """Markdown list: one line per row name of the comparison table."""
    return "\n".join(f"- **{name}**: {method_note(name)}" for name in names)


def weights_table(source_names: list[str], runs: list[SeedResult]) -> str:
    """Markdown: one row per pipeline seed, prediction error and weight (eq. 4) per source, and CARoL's weights
    where they differ (quality-aware: AdaptConfig.quality_eta > 0)."""
    tilted = any(not np.array_equal(r.weights, r.context.weights) for r in runs)
    head = "| seed | " + " | ".join(f"error {n} | weight {n}" for n in source_names)
    head += "".join(f" | CARoL weight {n}" for n in source_names) if tilted else ""
    rule = "|---" * (1 + (3 if tilted else 2) * len(source_names)) + "|"
    rows = []
    for r in runs:
        cells = [f"{e:.4f} | {w:.3f}" for e, w in zip(r.context.errors, r.context.weights, strict=True)]
        cells += [f"{w:.3f}" for w in r.weights] if tilted else []
        rows.append(f"| {r.seed} | " + " | ".join(cells) + " |")
    return "\n".join([head + " |", rule, *rows])


def comparison_table(runs: list[SeedResult]) -> str:
    """Markdown: success with 95% CI (pooled over seeds), roll, pitch (degrees) and time (s) per method."""
    lines = [
        "| method | success | 95% CI | |roll| deg | |pitch| deg | time s (successes) | per-seed success |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in runs[0].results:
        pooled: list[EpisodeResult] = [e for r in runs for e in r.results[name]]
        s = summarise(pooled)
        per_seed = [summarise(r.results[name])["success_rate"] for r in runs]
        low, high = s["success_ci95"]
        time = "no successes" if np.isnan(s["time_mean"]) else f"{s['time_mean']:.2f} +- {s['time_std']:.2f}"
        lines.append(
            f"| {name} | {sum(e.success for e in pooled)}/{len(pooled)} ({s['success_rate']:.2f}) | "
            f"[{low:.2f}, {high:.2f}] | {s['roll_mean']:.2f} +- {s['roll_std']:.2f} | "
            f"{s['pitch_mean']:.2f} +- {s['pitch_std']:.2f} | {time} | "
            f"{np.mean(per_seed):.2f} +- {np.std(per_seed):.2f} |"
        )
    return "\n".join(lines)


def run_title(cfg: AdaptConfig) -> str:
    """The heading of a run's summary and curves."""
    return f"CARoL on held-out {cfg.target}: {cfg.iterations} iterations x {cfg.episodes_per_iteration} episodes"


def headline_table(runs: list[SeedResult]) -> str:
    """Per seed, the benchmark's headline (docs/results/offroad.md) on this run's episodes: CARoL's success
    against the best SK of that seed and against PD, as differences of success rates (paired episodes)."""
    lines = ["| seed | CARoL | best SK | CARoL - best SK | CARoL - PD |", "|---|---|---|---|---|"]
    for r in runs:
        rate = {name: s["success_rate"] for name, s in r.summary.items()}
        best = max((n for n in rate if n.startswith("SK ")), key=lambda n: rate[n])
        carol = rate["CARoL"]
        versus_pd = f"{carol - rate['PD']:+.2f}" if "PD" in rate else "-"
        lines.append(f"| {r.seed} | {carol:.2f} | {best} {rate[best]:.2f} | {carol - rate[best]:+.2f} | {versus_pd} |")
    return "\n".join(lines) + "\n\nOne run's seeds; the benchmark's intervals over 10+ seeds: docs/results/offroad.md."


def summary_markdown(cfg: AdaptConfig, command: str, source_names: list[str], runs: list[SeedResult]) -> str:
    """A run's summary.md: command, methods legend, weights, held-out evaluation and the curves' link."""
    return (
        f"# {run_title(cfg)}\n\nCommand: `{command}`\n\n"
        f"Seeds: {[r.seed for r in runs]}; {cfg.eval_episodes} evaluation episodes per method and seed; "
        f"compute time {sum(r.timings['total_s'] for r in runs):.0f} s.\n\n"
        f"## Methods\n\n{methods_legend(list(runs[0].results))}\n\n"
        f"## Similarity weights\n\n{weights_table(source_names, runs)}\n\n"
        f"## Held-out evaluation\n\n{comparison_table(runs)}\n\n"
        f"## Headline\n\n{headline_table(runs)}\n\n"
        "Success rate (training episodes) and episode reward per adaptation episode: [curves.png](curves.png).\n"
    )


def write_episodes_csv(path: Path, runs: list[SeedResult]) -> None:
    """Every evaluation episode: method, pipeline seed and the EpisodeResult fields."""
    fields = ["method", "pipeline_seed", *EpisodeResult.__dataclass_fields__]
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for run in runs:
            for name, results in run.results.items():
                for result in results:
                    writer.writerow({"method": name, "pipeline_seed": run.seed, **result.to_dict()})


def plot_curves(path: Path, runs: list[SeedResult], title: str) -> None:
    """Success and reward vs adaptation episodes (mean over seeds); sources as dashed lines (SK)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, name in enumerate(runs[0].curves):
        episodes = np.array([row["episodes"] for row in runs[0].curves[name]])
        for ax, key in zip(axes, ("success", "reward"), strict=True):
            values = np.array([[row[key] for row in r.curves[name]] for r in runs], dtype=float)
            ax.plot(episodes, np.nanmean(values, axis=0), label=name, color=colours[i % len(colours)])
    sk = [n for n in runs[0].results if n.startswith("SK ")]
    for j, name in enumerate(sk):
        pooled = [e for r in runs for e in r.results[name]]
        style = {"linestyle": "--", "color": colours[(len(runs[0].curves) + j) % len(colours)], "label": name}
        axes[0].axhline(np.mean([e.success for e in pooled]), **style)
        axes[1].axhline(np.mean([e.episode_return for e in pooled]), **style)
    for ax, label in zip(axes, ("success rate (training episodes)", "episode reward"), strict=True):
        ax.set_xlabel("adaptation episodes")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

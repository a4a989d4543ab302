"""Context weights (eqs. 3-4) of the CarRacing sources on every target, next to the paper's Table IV.

A target's context is the on-road (speed, gyroscope) transitions of the explorer (transitions.py) on that
friction; each source's transition model predicts them and eq. 4 turns the errors into weights. One result
file per target (OUT/units/TARGET.json) holds every context seed's errors and weights; a rerun keeps those
made with the same study settings and transition models and computes the rest.
"""

from __future__ import annotations

import hashlib
import json
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import spearmanr

import carol
from carol.knowledge import TRANSITION_FILE
from experiments.carracing.env import make_car_racing
from experiments.carracing.tasks import PAPER_WEIGHTS, SOURCE_TASKS, TARGET_TASKS, target_friction
from experiments.carracing.transitions import collect_on_road
from runkit.errors import UsageError
from runkit.runs import write_json

UNITS = "units"


@dataclass(frozen=True)
class WeightsStudy:
    """What a weights unit depends on besides the transition models."""

    context_steps: int
    seeds: list[int]
    temperature: float
    reduction: str


def load_transition_models(root: Path) -> dict[str, carol.TransitionModel]:
    """The transition models of T1..T3 under ``root`` (ROOT/Tn/transition.pt; UsageError naming a missing one)."""
    models = {}
    for name in SOURCE_TASKS:
        path = root / name / TRANSITION_FILE
        if not path.is_file():
            raise UsageError(f"no transition model {path}; fit it with `python -m experiments.carracing "
                             f"transitions --sources {root}` or train the source")  # fmt: skip
        try:
            models[name] = carol.load_transition_model(path)
        except carol.TransitionModelLoadError as err:
            raise UsageError(str(err)) from None
    return models


def model_digests(root: Path) -> dict[str, str]:
    """sha256 of each source's transition.pt, by source name."""
    return {name: hashlib.sha256((root / name / TRANSITION_FILE).read_bytes()).hexdigest() for name in SOURCE_TASKS}


def context_seed(name: str, seed: int) -> int:
    """The reset seed of context ``seed`` on target ``name``: its place in a..h (a written-out friction:
    10 + crc32(name) mod 100,000) plus 1,000,000 per context seed, the same in any subset of targets."""
    order = list(TARGET_TASKS)
    offset = order.index(name) if name in TARGET_TASKS else len(order) + zlib.crc32(name.encode()) % 100_000
    return offset + 1_000_000 * seed


def target_unit(name: str, models: dict[str, carol.TransitionModel], study: WeightsStudy) -> dict[str, Any]:
    """Errors and weights of every context seed on target ``name``, their mean, and the per-row Spearman
    correlation between |mu_target - mu_source| and the mean weight."""
    friction, errors, weights = target_friction(name), [], []
    for seed in study.seeds:
        data = collect_on_road(make_car_racing(friction), study.context_steps, seed=context_seed(name, seed))
        e = carol.prediction_errors(list(models.values()), data, reduction=study.reduction)  # type: ignore[arg-type]
        errors.append([round(float(x), 5) for x in e])
        weights.append([float(w) for w in carol.similarity_weights(e, study.temperature)])
    mean = np.mean(weights, axis=0)
    paper = PAPER_WEIGHTS.get(name)
    return {
        "target": name, "friction": friction, "errors": errors, "weights": weights, "mean": mean.tolist(),
        "range": [np.min(weights, axis=0).tolist(), np.max(weights, axis=0).tolist()],
        "spearman": distance_spearman(friction, mean), "top_source": list(SOURCE_TASKS)[int(np.argmax(mean))],
        "paper_weights": None if paper is None else list(paper),
        "paper_spearman": None if paper is None else distance_spearman(friction, np.array(paper)),
        "paper_top_source": None if paper is None else list(SOURCE_TASKS)[int(np.argmax(paper))],
    }  # fmt: skip


def distance_spearman(friction: float, weights: np.ndarray) -> float | None:
    """Spearman's rho between |friction - mu_source| and the sources' weights (None when undefined: equal
    weights or equal distances)."""
    distance = [abs(friction - mu) for mu in SOURCE_TASKS.values()]
    if np.ptp(weights) == 0 or np.ptp(distance) == 0:
        return None
    return round(float(spearmanr(distance, weights).statistic), 3)


def _unit_is_current(path: Path, key: dict[str, Any], force: bool) -> bool:
    """True if the unit file at ``path`` was made with ``key`` (study and models); False if there is none or
    ``force``; UsageError for one made otherwise."""
    if force or not path.is_file():
        return False
    if json.loads(path.read_text()).get("made_with") != key:
        raise UsageError(f"{path} was made with other settings or transition models; pass --force to recompute it")
    return True


def weights_record(models: dict[str, carol.TransitionModel], targets: list[str], study: WeightsStudy, out: Path,
                   digests: dict[str, str], *, force: bool) -> dict[str, Any]:  # fmt: skip
    """Every target's unit (computed where missing, kept where current), and the argmax match count."""
    key = {"study": asdict(study), "transition_models": digests}
    paths = {name: out / UNITS / f"{name}.json" for name in targets}
    current = {name: _unit_is_current(path, key, force) for name, path in paths.items()}  # checks all first
    units = {}
    for name, path in paths.items():
        if not current[name]:
            write_json(path, {**target_unit(name, models, study), "made_with": key})
        units[name] = json.loads(path.read_text())
    rows = {n: {k: v for k, v in u.items() if k != "made_with"} for n, u in units.items()}
    judged = [r for r in rows.values() if r["paper_top_source"] is not None]
    matches = sum(r["top_source"] == r["paper_top_source"] for r in judged)
    return {"sources": dict(SOURCE_TASKS), **key, "targets": rows, "argmax_matches": matches,
            "argmax_judged": len(judged)}  # fmt: skip


def _cells(values: list[float]) -> str:
    return " / ".join(f"{v:.2f}" for v in values)


def format_weights(record: dict[str, Any]) -> str:
    """Markdown: per target, the mean weights with their range over seeds, the paper's, and both Spearmans."""
    names = " / ".join(SOURCE_TASKS)
    lines = [f"| target (mu) | mean {names} | range over seeds | paper {names} | rho | paper rho | argmax = paper |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, row in record["targets"].items():
        low, high = row["range"]
        spread = " / ".join(f"{a:.2f}-{b:.2f}" for a, b in zip(low, high, strict=True))
        paper = "-" if row["paper_weights"] is None else _cells(row["paper_weights"])
        same = (
            "-"
            if row["paper_top_source"] is None
            else ("yes" if row["top_source"] == row["paper_top_source"] else "no")
        )
        lines.append(f"| {name}: {row['friction']:g} | {_cells(row['mean'])} | {spread} | {paper} | "
                     f"{row['spearman']} | {row['paper_spearman']} | {same} |")  # fmt: skip
    lines.append(
        f"\nargmax source equal to the paper's on {record['argmax_matches']} of {record['argmax_judged']} rows"
    )
    return "\n".join(lines)


def fit_and_save_transition(name: str, folder: Path, steps: int, epochs: int, seed: int) -> dict[str, Any]:
    """Fit source task ``name``'s transition model (sources.fit_transition) and write transition.pt and
    transition.json (its card entry) into ``folder``; returns the card entry."""
    from experiments.carracing.sources import fit_transition

    model, card = fit_transition(SOURCE_TASKS[name], steps, epochs, seed)
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / TRANSITION_FILE)
    write_json(folder / "transition.json", card)
    return card

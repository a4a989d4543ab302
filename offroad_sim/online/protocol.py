"""The changing-ground benchmark's protocol: targets, methods, settings, seeds and unit files.

A unit is one (target, method, pipeline seed): one JSON file <out>/<target>/parts/seed<s>/<method>.json (the
layout of offroad_sim.adaptation.pipeline.PartStore, whose context and adaptation units it shares), written
atomically when it ends, so a rerun continues where the last one stopped.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.seeds import HELD_OUT_EVAL, PIPELINE_STRIDE
from runkit.errors import UsageError
from runkit.runs import write_json

TARGETS: dict[str, bool] = {
    "ridge-concrete-grass": True,
    "ridge-grass-concrete": True,
    "ridge-patches": True,
    "rock-patches": True,
    "rock": False,
}
"""Target terrain preset -> whether its friction changes along the route (the stationary rock field last)."""
ADAPTED = ("CARoL", "CARoL quality", "PD")
"""Methods that adapt a target policy with Algorithm 1 (offroad_sim.adaptation's pipeline)."""
EVALUATED = ("CARoL online", "CARoL whole", "oracle switcher", "SK concrete", "SK grass")
"""Methods that only drive: no training on the target."""
METHODS = ("CARoL online", "oracle switcher", "SK concrete", "SK grass", "CARoL whole", "PD", "CARoL", "CARoL quality")
"""Every method, cheapest first (the order of a plan)."""
ONLINE_METHODS = ("CARoL online",)
"""Methods whose weights change during an episode (their units record the tracking latency)."""
CONTEXT_METHODS = ("CARoL", "CARoL quality", "CARoL whole")
"""Methods that need the context weights measured at the start (the pipeline's 'context' unit)."""
SOURCES = (Path("policies/concrete"), Path("policies/grass"))
"""The source pair, concrete (0.9) first: 'weight' means the concrete source's weight."""
ORACLE_THRESHOLD = 0.65
"""The oracle switcher drives SK concrete where info["friction_under_wheels"] >= this, SK grass elsewhere;
also the side of the ground a weight is compared with (the midpoint of 0.4 and 0.9)."""
ETA_EVAL = 700_000
"""Reset seeds of each source's evaluation on a training target of eta (offroad_sim.online.eta)."""
PIPELINE_SEEDS = tuple(range(10))
"""The pipeline seeds of the full measurement."""


@dataclasses.dataclass(frozen=True)
class OnlineConfig:
    """Everything a unit depends on apart from its target, method and seed (the benchmark folder's config.json)."""

    eval_episodes: int = 100
    """Evaluation episodes per unit (reset seeds seeds.HELD_OUT_EVAL, the same for every method)."""
    context_trials: int = 320
    """Context trials of the weights measured once at the start (offroad_sim.adaptation's fixed budget)."""
    iterations: int = 10
    """Algorithm 1's iterations (the paper: 10)."""
    episodes_per_iteration: int = 8
    """On-policy episodes per iteration (the paper: 8)."""
    quality_episodes: int = 10
    """Quality trials per source of CARoL quality (target episodes beyond CARoL's budget: 2 x this)."""
    eta: float | None = None
    """CARoL quality's eta (None: read from <out>/eta.json, the choice on the training targets)."""
    temperature: float = 0.1
    """Eq. 4's temperature, for the weights measured at the start and for the online weights."""
    half_life: float = 10.0
    """The online weights' half-life, transitions (10 steps = 1 s, about a 1-2 m band at 1-2 m/s)."""
    trace_episodes: int = 3
    """Episodes per online unit whose per-step weight and friction are kept (the weight-trace plot)."""

    def adapt_config(self, target: str) -> AdaptConfig:
        """The adaptation pipeline's settings on `target`: its preset's friction, this budget, no CARoL+."""
        return AdaptConfig(target=target, friction=None, context_trials=self.context_trials,
                           context_max_trials=self.context_trials, temperature=self.temperature,
                           iterations=self.iterations, episodes_per_iteration=self.episodes_per_iteration,
                           plus=False, eval_episodes=self.eval_episodes,
                           quality_episodes=self.quality_episodes)  # fmt: skip


Unit = tuple[str, str, int]
"""(target, method, pipeline seed)."""


def file_stem(method: str) -> str:
    """A method's part-file stem: 'CARoL online' -> 'CARoL_online' (offroad_sim.adaptation.pipeline's rule)."""
    return method.replace(" ", "_").replace("+", "plus")


def unit_path(out: Path, unit: Unit) -> Path:
    """The file of `unit` under benchmark folder `out`."""
    target, method, seed = unit
    return out / target / "parts" / f"seed{seed}" / f"{file_stem(method)}.json"


def plan(targets=None, methods=None, seeds=PIPELINE_SEEDS) -> list[Unit]:
    """The units of `targets` x `methods` x `seeds` (None: all), seed-major, cheapest method first."""
    targets = list(TARGETS) if targets is None else [t for t in TARGETS if t in targets]
    methods = list(METHODS) if methods is None else [m for m in METHODS if m in methods]
    return [(t, m, s) for s in seeds for m in methods for t in targets]


def eval_seeds(seed: int, episodes: int) -> list[int]:
    """The evaluation reset seeds of pipeline `seed` (those of offroad_sim.adaptation.pipeline.evaluate)."""
    first = HELD_OUT_EVAL + PIPELINE_STRIDE * seed
    return list(range(first, first + episodes))


def check_config(out: Path, cfg: OnlineConfig) -> None:
    """Refuse (UsageError) a benchmark folder whose units were made with other settings; record `cfg` otherwise."""
    path = out / "config.json"
    wanted: dict[str, Any] = dataclasses.asdict(cfg)
    if path.is_file():
        recorded = json.loads(path.read_text())
        differ = sorted(k for k in wanted if recorded.get(k) != wanted[k])
        if differ:
            raise UsageError(f"{out} holds units made with other settings ({', '.join(differ)}; see {path}); "
                             "pass the same settings or another --out")  # fmt: skip
        return
    write_json(path, wanted)

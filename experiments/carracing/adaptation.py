"""The CarRacing adaptation study: one run per (target, method, seed) with CARoL, CARoL+, PD or LfS, and SK.

Every method trains the same lighter target network on the target friction with Algorithm 1's code path
(carol.CarolPPO, PPO rollouts of the sources' recipe): CARoL minimises only the divergence to the sources
weighted by the target's context weights, CARoL+ adds PPO's loss, PD uses uniform weights and LfS is plain PPO
with the sources' recipe (no sources). The context weights of (target, seed) come from the weights table's
code (context.target_unit on one context seed), are computed once and kept in OUT/context/TARGET/seedN.json,
and every CARoL/CARoL+ run records them.

Every run evaluates its target policy (mean action) every ``eval_every`` env steps on the same reset seeds
for every method and writes one JSON file, OUT/results/TARGET/METHOD/seedN.json (curve, final evaluation,
weights, settings, sources' sha256, seconds). A run is claimed with a lock while it is computed
(runkit.locking.compute_once): concurrent studies on one OUT compute each run once, and a rerun skips the
finished ones. A run lasts minutes and keeps no checkpoint: a killed run is rerun whole, and because every
piece is seeded (SB3's seed, the envs' reset seeds, torch on one CPU thread) the rerun writes the same record
as an uninterrupted run, apart from its seconds.

SK (each source applied directly) is evaluated once per target on the final evaluation's episodes, which
begin with the curve's, and kept in OUT/sk.json with the per-episode returns.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from experiments.carracing.settings import CONTEXT_STEPS, REDUCTION, SOURCE_PPO, TEMPERATURE, SourceSettings
from experiments.carracing.tasks import SOURCE_TASKS, target_friction
from runkit.errors import UsageError
from runkit.locking import compute_once, exclusive_lock
from runkit.ppo import PPOHyperparameters
from runkit.provenance import source_digests
from runkit.runs import write_json
from runkit.sweep import run_shared_tasks, run_tasks

if TYPE_CHECKING:  # the module stays light to import: the CLI checks its arguments before torch loads
    import carol

#: (rl_coef, knowledge_coef, weights) of each method: "context" = the target's context weights.
METHODS: Final[dict[str, tuple[float, float, str | None]]] = {
    "CARoL": (0.0, 1.0, "context"),
    "CARoL+": (1.0, 1.0, "context"),
    "PD": (0.0, 1.0, "uniform"),
    "LfS": (1.0, 0.0, None),
}
#: First reset seed of every evaluation (curve, final, SK): apart from the model cards' 10,000.., the
#: context seeds (target index + 1,000,000 x seed) and the training envs' (the run's seed + env index).
EVAL_SEED = 20_000
#: Subfolders of a study's output: one JSON per finished run, one per (target, seed) context.
RESULTS_FOLDER, CONTEXT_FOLDER = "results", "context"
SK_FILE = "sk.json"
#: CarRacing-v3's episode limit, env steps (env.EPISODE_STEPS; a test keeps the two equal).
EPISODE_STEPS = 1000


@dataclass(frozen=True)
class AdaptationSettings:
    """One adaptation run's budget, evaluation and learner, the same for every method.

    Budget: 49,152 env steps (24 PPO rollouts of 8 envs x 256 steps, about 50,000), sized for 2 shared cores:
    one such run takes about a minute in one process (46 s for CARoL with its evaluations, measured under a
    load of 3.6), so the default study (4 targets x 4 methods x 5 seeds) takes about an hour with 2 jobs; the
    paper's 2M steps per run would take 40 times as long (days). ``timesteps`` and ``eval_every`` are whole
    rollouts (multiples of ``n_envs x ppo.n_steps``).

    Target network: the paper's lighter actor on the feature observation, an MLP of ``target_net`` = (64, 64)
    tanh hidden layers for actor and critic, narrower than the sources' (128, 128). ``ppo`` is the sources'
    recipe (settings.SOURCE_PPO: Adam, gamma 0.99, lr 3e-4) on as many envs as theirs (``n_envs``): LfS uses it
    as is, the CARoL methods for their rollouts and updates; ``divergence`` is CarolPPO's D. Evaluations:
    ``eval_episodes`` (curve) and ``final_eval_episodes`` (final, SK) episodes of the mean action from reset
    seed EVAL_SEED, episodes of at most ``episode_steps`` env steps (training too). ``context_steps``: explorer
    env steps of context per (target, seed), as in the weights table.
    """

    timesteps: int = 49_152
    eval_every: int = 4_096
    eval_episodes: int = 5
    final_eval_episodes: int = 20
    context_steps: int = CONTEXT_STEPS
    target_net: tuple[int, ...] = (64, 64)
    n_envs: int = SourceSettings.n_envs
    ppo: PPOHyperparameters = SOURCE_PPO
    divergence: str = "kl"
    episode_steps: int = EPISODE_STEPS

    def __post_init__(self) -> None:
        object.__setattr__(self, "target_net", tuple(self.target_net))
        rollout = self.rollout
        for name in ("timesteps", "eval_every"):
            value = getattr(self, name)
            if value < rollout or value % rollout:
                raise ValueError(f"{name} must be whole rollouts, a multiple of {rollout} env steps (n_envs x "
                                 f"ppo.n_steps = {self.n_envs} x {self.ppo.n_steps}), got {value}")  # fmt: skip
        for name in ("eval_episodes", "final_eval_episodes", "context_steps", "episode_steps", "n_envs"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.eval_episodes > self.final_eval_episodes:  # SK's curve value reuses the final evaluation's episodes
            raise ValueError(f"eval_episodes must be at most final_eval_episodes ({self.final_eval_episodes}), got "
                             f"{self.eval_episodes}")  # fmt: skip

    @property
    def rollout(self) -> int:
        """Env steps of one PPO rollout (one update)."""
        return self.n_envs * self.ppo.n_steps

    def record(self) -> dict[str, Any]:
        """The settings as a run file stores them (JSON types)."""
        return json.loads(json.dumps(asdict(self)))


@dataclass(frozen=True)
class RunSpec:
    """Which run: target (a..h or a friction written out), method (METHODS) and seed."""

    target: str
    method: str
    seed: int

    def path(self, out: Path) -> Path:
        """``out/results/TARGET/METHOD/seedN.json``."""
        return out / RESULTS_FOLDER / self.target / self.method / f"seed{self.seed}.json"


def source_folders(root: Path) -> list[Path]:
    """ROOT/T1..T3, each checked to hold a trained source and its transition model (UsageError otherwise)."""
    folders = [root / name for name in SOURCE_TASKS]
    for folder in folders:
        for file in ("model.zip", "source.json", "transition.pt"):
            if not (folder / file).is_file():
                raise UsageError(f"no {file} in {folder}: train the source with `python -m experiments.carracing "
                                 f"sources --out {root}`")  # fmt: skip
    return folders


def sources_digests(root: Path) -> dict[str, dict[str, str]]:
    """sha256 of the source files under ``root`` (runkit.provenance.source_digests), checked first."""
    return source_digests(source_folders(root))


def context_path(out: Path, target: str, seed: int) -> Path:
    """``out/context/TARGET/seedN.json``: the context weights of (target, seed)."""
    return out / CONTEXT_FOLDER / target / f"seed{seed}.json"


def context_key(settings: AdaptationSettings, digests: dict[str, dict[str, str]]) -> dict[str, Any]:
    """What a context file depends on: the context study (context.WeightsStudy's fields but the seed) and the
    transition models."""
    study = {"context_steps": settings.context_steps, "temperature": TEMPERATURE, "reduction": REDUCTION}
    return {"study": study, "transition_models": {n: d["transition.pt"] for n, d in digests.items()}}


def found_context(out: Path, target: str, seed: int, key: dict[str, Any]) -> list[float] | None:
    """The context weights of (target, seed) in ``out``, None when not computed; UsageError when made with
    another context study or other transition models."""
    path = context_path(out, target, seed)
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    if record["made_with"] != key:
        raise UsageError(f"{path} was made with other context settings or sources; pass --force or another --out")
    return record["weights"]


def context_weights(target: str, seed: int, settings: AdaptationSettings, sources_root: Path, out: Path) -> list[float]:
    """Eq. 4's weights of T1..T3 on ``target`` from context seed ``seed`` (context.target_unit), computed once
    and kept in OUT/context/TARGET/seedN.json."""
    from experiments.carracing import context

    key = context_key(settings, sources_digests(sources_root))

    def make() -> list[float]:
        models = context.load_transition_models(sources_root)
        study = context.WeightsStudy(settings.context_steps, [seed], TEMPERATURE, REDUCTION)
        unit = context.target_unit(target, models, study)
        write_json(context_path(out, target, seed), {"target": target, "seed": seed, "errors": unit["errors"][0],
                                                     "weights": unit["weights"][0], "made_with": key})  # fmt: skip
        return unit["weights"][0]

    weights = compute_once(context_path(out, target, seed), True, lambda: found_context(out, target, seed, key), make)
    assert weights is not None  # compute_once returns None only without waiting
    return weights


def method_weights(method: str, context_w: list[float] | None) -> np.ndarray | None:
    """The source weights a method uses: context weights (CARoL, CARoL+), uniform (PD) or none (LfS)."""
    import carol

    kind = METHODS[method][2]
    if kind == "context":
        assert context_w is not None
        return np.asarray(context_w, dtype=np.float64)
    return carol.uniform_weights(len(SOURCE_TASKS)) if kind == "uniform" else None


def found_run(
    spec: RunSpec, settings: AdaptationSettings, out: Path, digests: dict[str, dict[str, str]]
) -> dict | None:
    """The record of ``spec``'s finished run in ``out``, None when it has no file yet; UsageError when it was
    made with other settings or (a method that uses them) other source files."""
    path = spec.path(out)
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    if record["settings"] != settings.record():
        raise UsageError(f"{path} was made with other settings; pass --force or choose another --out")
    if record["sources"] != (digests if METHODS[spec.method][1] > 0 else None):
        raise UsageError(f"{path} was made with other sources; pass --force or choose another --out")
    return record


def target_env(friction: float, settings: AdaptationSettings) -> Any:
    """The target task of road friction ``friction`` with episodes of at most ``settings.episode_steps``."""
    from experiments.carracing.env import make_car_racing

    return make_car_racing(friction, max_episode_steps=settings.episode_steps)


def build_target(spec: RunSpec, sources: list[carol.Source], weights: np.ndarray | None,
                 settings: AdaptationSettings) -> carol.CarolPPO:  # fmt: skip
    """The untrained target of one method: CarolPPO with ``target_net`` on ``n_envs`` target envs, seeded."""
    from stable_baselines3.common.env_util import make_vec_env

    import carol

    rl_coef, knowledge_coef, _ = METHODS[spec.method]
    friction = target_friction(spec.target)
    env = make_vec_env(lambda: target_env(friction, settings), n_envs=settings.n_envs, seed=spec.seed)
    use = sources if weights is not None else []
    return carol.CarolPPO.mlp(env, use, weights, settings.target_net, rl_coef=rl_coef, knowledge_coef=knowledge_coef,
                              divergence=settings.divergence, seed=spec.seed, device="cpu", verbose=0,
                              policy_kwargs={"log_std_init": settings.ppo.log_std_init},
                              **settings.ppo.sb3_kwargs())  # fmt: skip


def evaluate(model: Any, friction: float, settings: AdaptationSettings, episodes: int) -> carol.Evaluation:
    """``episodes`` episodes of the mean action, reset seeds EVAL_SEED.. (the same for every method and SK)."""
    import carol

    return carol.evaluate_source(model, target_env(friction, settings), range(EVAL_SEED, EVAL_SEED + episodes))


class _Curve:
    """Adaptation callback: evaluates the target every ``eval_every`` env steps and at the budget's end."""

    def __init__(self, model: Any, friction: float, settings: AdaptationSettings) -> None:
        self.model, self.friction, self.settings = model, friction, settings
        self.points: list[list[float]] = []  # [env steps, mean return]
        self.seconds = 0.0

    def evaluate(self, steps: int) -> None:
        start = time.perf_counter()
        evaluation = evaluate(self.model, self.friction, self.settings, self.settings.eval_episodes)
        self.points.append([steps, round(evaluation.mean, 2)])
        self.seconds += time.perf_counter() - start

    def __call__(self, metrics: dict[str, float]) -> bool:
        steps = int(metrics["env_steps"])
        if steps % self.settings.eval_every == 0 or steps >= self.settings.timesteps:
            self.evaluate(steps)
        return True


def adapt(spec: RunSpec, settings: AdaptationSettings, sources_root: Path, out: Path) -> dict[str, Any]:
    """Train one method's target for ``settings.timesteps`` env steps with its evaluation curve and final
    evaluation; returns the run's record (`run_one` writes it)."""
    import torch

    import carol
    from experiments.carracing.sources import return_summary

    torch.set_num_threads(1)
    start = time.perf_counter()
    digests = sources_digests(sources_root)
    uses_sources, uses_context = METHODS[spec.method][1] > 0, METHODS[spec.method][2] == "context"
    context_w = context_weights(spec.target, spec.seed, settings, sources_root, out) if uses_context else None
    weights = method_weights(spec.method, context_w)
    sources = [carol.load_source(folder) for folder in source_folders(sources_root)] if uses_sources else []
    model = build_target(spec, sources, weights, settings)
    friction = target_friction(spec.target)
    curve = _Curve(model, friction, settings)
    curve.evaluate(0)
    model.adapt(settings.timesteps // settings.rollout, callback=curve)
    final = evaluate(model, friction, settings, settings.final_eval_episodes)
    return {
        **asdict(spec), "friction": friction,
        "weights": None if weights is None else [round(float(w), 4) for w in weights],
        "context_weights": context_w, "sources": digests if uses_sources else None,
        "settings": settings.record(), "env_steps": int(model.num_timesteps), "curve": curve.points,
        "final": {**return_summary(list(final.returns)), "returns": [round(r, 2) for r in final.returns]},
        "eval_seconds": round(curve.seconds, 1), "seconds": round(time.perf_counter() - start, 1),
    }  # fmt: skip


def run_one(spec: RunSpec, settings: AdaptationSettings, sources_root: Path, out: Path,
            wait: bool = True) -> dict[str, Any] | None:  # fmt: skip
    """Run (or find, if its file exists) one adaptation and write its JSON; returns the record, or None when
    ``wait`` is False and another call is running it (runkit.sweep.run_shared_tasks)."""
    if spec.method not in METHODS:
        raise UsageError(f"unknown method {spec.method!r}: use one of {', '.join(METHODS)}")
    digests = sources_digests(sources_root)

    def run() -> dict[str, Any]:
        record = adapt(spec, settings, sources_root, out)
        write_json(spec.path(out), record)
        print(f"[{spec.target} {spec.method} seed {spec.seed}] final {record['final']['mean']:.1f} "
              f"({record['seconds']:.0f} s)", flush=True)  # fmt: skip
        return record

    return compute_once(spec.path(out), wait, lambda: found_run(spec, settings, out, digests), run)


def _run_job(job: tuple[RunSpec, AdaptationSettings, Path, Path], wait: bool = True) -> dict[str, Any] | None:
    """`run_one` of one job tuple, in a worker process (runkit.sweep.run_shared_tasks)."""
    return run_one(*job, wait=wait)


def sk_key(settings: AdaptationSettings, digests: dict[str, dict[str, str]]) -> dict[str, Any]:
    """What the SK file depends on: its episodes and the source files."""
    return {"first_seed": EVAL_SEED, "episodes": settings.final_eval_episodes,
            "episode_steps": settings.episode_steps, "sources": digests}  # fmt: skip


def _sk_row(job: tuple[Path, list[str], AdaptationSettings]) -> dict[str, Any]:
    """One source's SK on each target: return summary and per-episode returns (worker-process safe)."""
    import torch

    import carol
    from experiments.carracing.sources import return_summary

    folder, targets, settings = job
    torch.set_num_threads(1)
    model = carol.load_source(folder).model
    row = {}
    for target in targets:
        evaluation = evaluate(model, target_friction(target), settings, settings.final_eval_episodes)
        row[target] = {**return_summary(list(evaluation.returns)), "returns": [round(r, 2) for r in evaluation.returns]}
    return row


def source_knowledge(targets: Sequence[str], settings: AdaptationSettings, sources_root: Path, out: Path,
                     jobs: int) -> dict[str, Any]:  # fmt: skip
    """OUT/sk.json: per target, each source's SK on the final evaluation's episodes, computed for the targets
    it lacks; UsageError when it was made with other episodes or sources."""
    path, key = out / SK_FILE, sk_key(settings, sources_digests(sources_root))
    record = json.loads(path.read_text()) if path.is_file() else {"made_with": key, "targets": {}}
    if record["made_with"] != key:
        raise UsageError(f"{path} was made with other evaluation settings or sources; pass --force or another --out")
    missing = [t for t in targets if t not in record["targets"]]
    if missing:
        folders = source_folders(sources_root)
        rows = run_tasks(_sk_row, [(folder, missing, settings) for folder in folders], jobs)
        for target in missing:
            record["targets"][target] = {folder.name: row[target] for folder, row in zip(folders, rows, strict=True)}
        write_json(path, record)
    return record


def check_study(specs: list[RunSpec], settings: AdaptationSettings, sources_root: Path, out: Path) -> None:
    """UsageError before any work for a finished run, context or SK file of ``out`` made otherwise."""
    digests = sources_digests(sources_root)
    key = context_key(settings, digests)
    for spec in specs:
        found_run(spec, settings, out, digests)
        found_context(out, spec.target, spec.seed, key)
    for path in sorted((out / RESULTS_FOLDER).glob("*/*/seed*.json")):  # the runs this call does not ask for too
        if json.loads(path.read_text())["settings"] != settings.record():
            raise UsageError(f"{path} was made with other settings; pass --force or choose another --out")
    if (out / SK_FILE).is_file() and json.loads((out / SK_FILE).read_text())["made_with"] != sk_key(settings, digests):
        raise UsageError(f"{out / SK_FILE} was made with other evaluation settings or sources; pass --force or "
                         "another --out")  # fmt: skip


def study_lock(out: Path) -> Path:
    """The lock file that the processes sharing a study folder take around its checks and its report."""
    return out / ".study.lock"


def study(targets: Sequence[str], methods: Sequence[str], seeds: Sequence[int], settings: AdaptationSettings,
          sources_root: Path, out: Path, jobs: int) -> None:  # fmt: skip
    """Every pending (target, method, seed) run in ``jobs`` processes (finished ones skipped) and SK of every
    target (adaptation_report.run_study adds the report)."""
    specs = [RunSpec(t, m, s) for s in seeds for t in targets for m in methods]
    unknown = sorted({m for m in methods if m not in METHODS})
    if unknown:
        raise UsageError(f"unknown methods {', '.join(unknown)}: use {', '.join(METHODS)}")
    with exclusive_lock(study_lock(out)):
        check_study(specs, settings, sources_root, out)
        source_knowledge(targets, settings, sources_root, out, jobs)
    run_shared_tasks(_run_job, [(spec, settings, sources_root, out) for spec in specs], jobs)

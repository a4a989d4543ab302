"""One adaptation run per (target, method, seed): CARoL, CARoL+, PD, LfS, MAML on carol/'s TD3 or DQN learners.

MAML (first order: `carol.reptile`) starts the plain learner from an initialisation meta-trained over the
four source tasks, once per (algorithm, seed) and shared by every target (`meta_train`, written under
``OUT/meta/``); its cost in env steps and seconds is recorded with it and with every run that uses it.

Every run writes a JSON file with its deterministic evaluation curve (mean return of ``eval_episodes``
fixed-seed episodes every ``eval_every`` env steps), its training-episode returns and a final evaluation.
Finished runs are skipped when the comparison is re-run, so an interrupted sweep resumes where it stopped.
Each run (and each meta-initialisation) is claimed with a lock on its file while it is computed, so calls that
share an output folder can be given overlapping runs: each is computed once.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

import carol
from experiments.lunarlander.context import load_sources
from experiments.lunarlander.env import make_lunar_lander
from experiments.lunarlander.settings import METHODS, AdaptSettings
from experiments.lunarlander.sk_matrix import returns_on_targets
from experiments.lunarlander.sources import continuous, evaluate_returns, return_summary
from experiments.lunarlander.tasks import SOURCE_TASKS, Task, target_task
from runkit.atomic import atomic_write
from runkit.errors import UsageError
from runkit.locking import compute_once
from runkit.runs import write_json

#: The paper's lighter target network (actor and critic / Q-network hidden layers), Sec. V-B.
TARGET_NET = (48, 96, 48)
#: Adaptation episodes are capped at 500 steps, as in the paper (sources: 1000).
TARGET_EPISODE_STEPS = 500
EVAL_SEED, FINAL_EVAL_SEED = 20_000, 30_000
#: The subfolder of a comparison's output that holds one JSON file per finished run. Not "runs": the
#: repository ignores every folder of that name (generated output), and a finished study is committed.
RESULTS_FOLDER = "results"


@dataclass(frozen=True)
class RunSpec:
    """Which run: algorithm (td3 = Algorithm 3, dqn = Algorithm 2), target, method and seed."""

    algorithm: str
    target: str
    method: str
    seed: int

    def path(self, root: Path) -> Path:
        """``root/results/ALGORITHM/TARGET/METHOD/seedN.json``."""
        return root / RESULTS_FOLDER / self.algorithm / self.target / self.method / f"seed{self.seed}.json"


def described_targets(out: Path, algorithm: str) -> list[str]:
    """The targets that ``out``'s study describes, by name: every one with a folder of runs (`RunSpec.path`'s
    layout) or a row in its weights_ALG.json (a target a study asked for before its first run finished);
    UsageError when that file cannot be read."""
    root = out / RESULTS_FOLDER / algorithm
    names = {p.name for p in root.iterdir() if p.is_dir()} if root.is_dir() else set()
    weights = out / f"weights_{algorithm}.json"
    if weights.is_file():
        try:
            names |= set(json.loads(weights.read_text())["table"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise UsageError(f"cannot read the study's weights file {weights}: {exc!r}") from None
    return sorted(names)


def target_env(task: Task, algorithm: str) -> Any:
    return make_lunar_lander(*task, continuous=continuous(algorithm), max_episode_steps=TARGET_EPISODE_STEPS)


def mean_return(model: Any, task: Task, algorithm: str, episodes: int, seed: int) -> list[float]:
    """Deterministic returns on the target task with the adaptation's 500-step episodes."""
    return evaluate_returns(model, task, algorithm, episodes, seed, episode_steps=TARGET_EPISODE_STEPS)


class _Recorder(BaseCallback):
    """Training-episode returns and a deterministic evaluation every ``every`` env steps."""

    def __init__(self, task: Task, algorithm: str, settings: AdaptSettings) -> None:
        super().__init__()
        self.task, self.algorithm, self.settings = task, algorithm, settings
        self.curve: list[tuple[int, float]] = []
        self.episodes: list[tuple[int, float]] = []
        self._ret = 0.0

    def evaluate(self) -> None:
        returns = mean_return(self.model, self.task, self.algorithm, self.settings.eval_episodes, EVAL_SEED)
        self.curve.append((int(self.num_timesteps), round(float(np.mean(returns)), 2)))

    def _on_training_start(self) -> None:
        self.evaluate()  # step 0: the initial target policy

    def _on_step(self) -> bool:
        self._ret += float(self.locals["rewards"][0])
        if self.locals["dones"][0]:
            self.episodes.append((int(self.num_timesteps), round(self._ret, 2)))
            self._ret = 0.0
        if self.num_timesteps % self.settings.eval_every == 0:
            self.evaluate()
        return True


def build_learner(
    spec: RunSpec, sources: list[carol.Source], weights: np.ndarray | None, settings: AdaptSettings
) -> Any:
    """The CarolTD3 / CarolDQN target learner of one method (LfS, MAML: no sources, plain TD3 / DQN)."""
    env = target_env(target_task(spec.target), spec.algorithm)
    return learner_on(env, spec.algorithm, spec.method, sources, weights, settings, spec.seed)


def learner_on(
    env: Any,
    algorithm: str,
    method: str,
    sources: list[carol.Source],
    weights: np.ndarray | None,
    settings: AdaptSettings,
    seed: int,
) -> Any:
    """`build_learner` on any lander env (MAML's meta-training builds it on the source tasks)."""
    rl_coef, knowledge_coef, _ = METHODS[method]
    use = sources if knowledge_coef > 0 else []
    common: dict[str, Any] = {
        "sources": use,
        "weights": weights if use else [],
        "rl_coef": rl_coef,
        "knowledge_coef": knowledge_coef,
        "learning_rate": settings.learning_rate,
        "gamma": settings.gamma,
        "batch_size": settings.batch_size,
        "train_freq": settings.train_freq,
        "learning_starts": settings.learning_starts,
        "policy_kwargs": {"net_arch": list(TARGET_NET), "optimizer_class": torch.optim.AdamW},
        "seed": seed,
    }
    if algorithm == "td3":
        noise = NormalActionNoise(np.zeros(2), settings.exploration_std * np.ones(2))
        return carol.CarolTD3("MlpPolicy", env, beta=settings.beta, action_noise=noise, **common)
    return carol.CarolDQN(
        "MlpPolicy",
        env,
        exploration_fraction=settings.exploration_fraction,
        exploration_final_eps=settings.exploration_final_eps,
        target_update_interval=settings.target_update_interval,
        **common,
    )


def meta_path(out: Path, algorithm: str, seed: int) -> Path:
    """Where MAML's meta-initialisation of (algorithm, seed) lives: a torch state dict, its card beside it."""
    return out / "meta" / algorithm / f"seed{seed}.pt"


def study_lock(out: Path, algorithm: str) -> Path:
    """The lock file that concurrent ``compare`` calls on ``out`` take in turn (runkit.locking.exclusive_lock)
    for the study's weights, SK and report files."""
    return out / f".compare_{algorithm}.lock"


def found_meta_training(out: Path, algorithm: str, seed: int, settings: AdaptSettings) -> dict[str, Any] | None:
    """The card of (algorithm, seed)'s meta-initialisation in ``out`` when its state and card exist, else None;
    UsageError when it was made with other settings."""
    path = meta_path(out, algorithm, seed)
    card = path.with_suffix(".json")
    if not (path.is_file() and card.is_file()):
        return None
    found = json.loads(card.read_text())
    if found["settings"] != asdict(settings):
        raise UsageError(f"{path} was made with other settings; pass --force or choose another --out")
    return found


def meta_train(job: tuple[str, int, AdaptSettings, Path], wait: bool = True) -> dict[str, Any] | None:
    """Meta-train (or find, if its files exist) MAML's initialisation of (algorithm, seed) over the source
    tasks T1..T4 (500-step episodes, as the targets'); returns its card (env steps, seconds, tasks drawn), or
    None when ``wait`` is False and another call is training it (runkit.sweep.run_shared_tasks)."""
    algorithm, seed, settings, out = job
    path = meta_path(out, algorithm, seed)

    def train() -> dict[str, Any]:
        torch.set_num_threads(1)
        tasks = [lambda task=task: target_env(task, algorithm) for task in SOURCE_TASKS.values()]
        result = carol.reptile(lambda env, s: learner_on(env, algorithm, "MAML", [], None, settings, s), tasks,
                               iterations=settings.maml_iterations, inner_timesteps=settings.maml_inner_timesteps,
                               meta_step=settings.maml_meta_step, seed=seed)  # fmt: skip
        atomic_write(path, lambda f: torch.save(result.state, f))
        body = {"algorithm": algorithm, "seed": seed, "source_tasks": list(SOURCE_TASKS),
                "tasks_drawn": [list(SOURCE_TASKS)[t] for t in result.tasks], "env_steps": result.env_steps,
                "wall_seconds": round(result.wall_seconds, 1), "settings": asdict(settings)}  # fmt: skip
        write_json(path.with_suffix(".json"), body)  # the card last: found_meta_training needs both files
        print(
            f"[{algorithm} MAML meta-training seed {seed}] {result.env_steps} env steps, {result.wall_seconds:.0f} s",
            flush=True,
        )
        return body

    # Calls on one `out` with other targets share this seed's initialisation: it is trained once, by one process.
    return compute_once(path, wait, lambda: found_meta_training(out, algorithm, seed, settings), train)


def method_weights(method: str, context: list[float]) -> np.ndarray | None:
    """The source weights a method uses: context weights (CARoL, CARoL+), uniform (PD) or none (LfS)."""
    kind = METHODS[method][2]
    if kind == "context":
        return np.asarray(context, dtype=np.float64)
    if kind == "uniform":
        return carol.uniform_weights(len(context))
    return None


def uses_sources(method: str) -> bool:
    """Whether a method's learner distils the sources (CARoL, CARoL+, PD), so its result depends on their files."""
    return METHODS[method][1] > 0


def source_record(method: str, digests: dict[str, dict[str, str]]) -> dict[str, dict[str, str]] | None:
    """What a run records of the sources it was made with: their files' sha256, or None where it uses none."""
    return digests if uses_sources(method) else None


def found_run(
    spec: RunSpec, settings: AdaptSettings, out: Path, context: list[float], digests: dict[str, dict[str, str]]
) -> dict[str, Any] | None:
    """The record of ``spec``'s finished run in ``out``, or None when it has no file yet. UsageError when it was
    made with other settings, with other weights than the target's ``context`` weights give this method now
    (another temperature or error form), or with other source files (``digests``:
    runkit.provenance.source_digests; LfS and MAML use none): by an earlier call, or by a concurrent one."""
    path = spec.path(out)
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    if record["settings"] != asdict(settings):
        raise UsageError(f"{path} was made with other settings; pass --force or choose another --out")
    weights = method_weights(spec.method, context)
    if record.get("weights") != (None if weights is None else rounded(weights)):
        raise UsageError(f"{path} was made with other context weights; pass --force or choose another --out")
    if record.get("sources") != source_record(spec.method, digests):
        raise UsageError(
            f"{path} was made with other sources (or before runs recorded them); pass --force or choose another --out"
        )
    return record


def rounded(weights: np.ndarray) -> list[float]:
    """Weights as a run's record stores them (4 decimals)."""
    return [round(float(w), 4) for w in weights]


def run_one(
    job: tuple[RunSpec, AdaptSettings, Path, Path, list[float], dict[str, dict[str, str]]], wait: bool = True
) -> dict[str, Any] | None:
    """Run (or find, if its file exists) one adaptation and write its JSON; returns the record, or None when
    ``wait`` is False and another call is running it (runkit.sweep.run_shared_tasks). ``job``: spec, settings,
    sources root, output folder, the target's context weights, the sources' file digests."""
    spec, settings, sources_root, out, context, digests = job

    def run() -> dict[str, Any]:
        record = adapt(spec, settings, sources_root, out, context, digests)
        write_json(spec.path(out), record)
        print(
            f"[{spec.algorithm} {spec.target} {spec.method} seed {spec.seed}] final "
            f"{record['final']['mean']:.1f} ({record['seconds']:.0f} s)",
            flush=True,
        )
        return record

    # Concurrent calls on one `out` may be given the same run: it is computed once, by one process.
    return compute_once(spec.path(out), wait, lambda: found_run(spec, settings, out, context, digests), run)


def adapt(
    spec: RunSpec,
    settings: AdaptSettings,
    sources_root: Path,
    out: Path,
    context: list[float],
    digests: dict[str, dict[str, str]],
) -> dict[str, Any]:
    """Train one method's target learner for ``settings.timesteps`` env steps, with its evaluation curve and
    final evaluation; returns the run's record (`run_one` writes it)."""
    torch.set_num_threads(1)
    start = time.perf_counter()
    sources = load_sources(sources_root, spec.algorithm)
    weights = method_weights(spec.method, context)
    model = build_learner(spec, sources, weights, settings)
    recorder = _Recorder(target_task(spec.target), spec.algorithm, settings)
    meta = None
    if spec.method == "MAML":
        meta = json.loads(meta_path(out, spec.algorithm, spec.seed).with_suffix(".json").read_text())
        state = torch.load(meta_path(out, spec.algorithm, spec.seed), weights_only=True)
        carol.fine_tune(model, state, settings.timesteps, callback=recorder)
    else:
        model.learn(settings.timesteps, callback=recorder)
    final = mean_return(model, target_task(spec.target), spec.algorithm, settings.final_eval_episodes, FINAL_EVAL_SEED)
    record = {
        **asdict(spec),
        "task": list(target_task(spec.target)),
        "weights": None if weights is None else rounded(weights),
        "sources": source_record(spec.method, digests),
        "settings": asdict(settings),
        "curve": recorder.curve,
        "train_episodes": recorder.episodes,
        "final": return_summary(final),
        "seconds": round(time.perf_counter() - start, 1),
    }
    if meta is not None:
        record["meta_training"] = {"env_steps": meta["env_steps"], "wall_seconds": meta["wall_seconds"]}
    return record


def source_knowledge(sources_root: Path, algorithm: str, targets: list[str], episodes: int) -> dict[str, Any]:
    """SK baseline of the comparison: each source applied directly to each target in the adaptation's 500-step
    episodes, reset seeds FINAL_EVAL_SEED.. (table[target][source])."""
    rows = {src.name: returns_on_targets(src.model, algorithm, targets, episodes, FINAL_EVAL_SEED,
                                         TARGET_EPISODE_STEPS)
            for src in load_sources(sources_root, algorithm)}  # fmt: skip
    return {target: {name: row[target] for name, row in rows.items()} for target in targets}

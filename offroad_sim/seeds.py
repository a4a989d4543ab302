"""Reset-seed ranges of every phase: each episode is `env.reset(seed=...)` with a seed from one range.

The ranges are disjoint (a test checks it for up to `PIPELINE_STRIDE` episodes per phase and 100 run
seeds), so no phase ever replays another phase's episode. A preset maps each reset seed to a terrain
geometry from its own pool (terrains.presets: training pools for concrete and grass, held-out for rock).
"""

from __future__ import annotations

CARD_EVAL = 0
"""A source's model-card evaluation: episode i uses reset seed i."""
TRAIN_EVAL = 10_000
"""Periodic evaluation during PPO training: episode i uses TRAIN_EVAL + i."""
SOURCE_CONTEXT = 20_000
"""A source's transition-model data: SOURCE_CONTEXT + PIPELINE_STRIDE * seed + i."""
TARGET_CONTEXT = 300_000
"""Adaptation step 1, the context trials on the target: TARGET_CONTEXT + PIPELINE_STRIDE * seed + i."""
ADAPTATION = 400_000
"""Adaptation step 3, the on-policy episodes of the target policy (first reset of its VecEnv)."""
HELD_OUT_EVAL = 500_000
"""Adaptation step 4, the held-out evaluation of every method: HELD_OUT_EVAL + PIPELINE_STRIDE * seed + i."""
QUALITY_TRIALS = 600_000
"""The quality trials of quality-aware weights (each source driven on the target, AdaptConfig.quality_eta > 0):
QUALITY_TRIALS + PIPELINE_STRIDE * seed + i."""
CONTEXT_EXTENSION = 800_000
"""Context trials past the PIPELINE_STRIDE-th of one run (the context-bias study's 1,280-trial reference):
CONTEXT_EXTENSION + PIPELINE_STRIDE * seed + i continues TARGET_CONTEXT's range (`context_seeds`)."""
PIPELINE_STRIDE = 1000
"""Seeds of one run seed within a range (the most episodes one phase of one run may use)."""
MAX_CONTEXT_TRIALS = 2 * PIPELINE_STRIDE
"""The most context trials one run may use: TARGET_CONTEXT's range, then CONTEXT_EXTENSION's."""


def phase_seeds(start: int, run_seed: int, count: int) -> list[int]:
    """The `count` reset seeds of run `run_seed` in the range beginning at `start`."""
    if not 0 <= count <= PIPELINE_STRIDE:
        raise ValueError(f"a phase of one run has at most {PIPELINE_STRIDE} episodes, got {count}")
    first = start + PIPELINE_STRIDE * run_seed
    return list(range(first, first + count))


def context_seeds(run_seed: int, count: int) -> list[int]:
    """The reset seeds of run `run_seed`'s first `count` context trials (at most MAX_CONTEXT_TRIALS):
    TARGET_CONTEXT's range, continued in CONTEXT_EXTENSION's."""
    if not 0 <= count <= MAX_CONTEXT_TRIALS:
        raise ValueError(f"one run has at most {MAX_CONTEXT_TRIALS} context trials, got {count}")
    head = min(count, PIPELINE_STRIDE)
    return phase_seeds(TARGET_CONTEXT, run_seed, head) + phase_seeds(CONTEXT_EXTENSION, run_seed, count - head)

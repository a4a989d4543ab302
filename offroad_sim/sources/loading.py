"""Load CARoL sources for OffroadNav: the artifact checks every command that takes --sources shares."""

from __future__ import annotations

import json
from pathlib import Path

from carol import Source, SourceLoadError, SpaceMismatchError, TransitionModelLoadError, check_sources, load_source
from offroad_sim.env import OffroadNavEnv
from runkit.errors import UsageError


def load_sources(paths: list[Path | tuple[Path, Path | None]]) -> list[Source]:
    """Load the sources (folders, or (model.zip, transition.pt or None) pairs: see carol.load_source) and check
    each policy and transition model against OffroadNav's observation and action spaces, and that the
    transition models predict the same dims; UsageError (naming the file and the mismatch) on any problem."""
    try:
        sources = [load_source(p) for p in paths]
        env = OffroadNavEnv(terrain="grass")
        check_sources(sources, env.observation_space, env.action_space)
    except (FileNotFoundError, SourceLoadError, SpaceMismatchError, TransitionModelLoadError) as err:
        raise UsageError(str(err)) from None
    dims = {tuple(s.transition_model.target_dims) for s in sources if s.transition_model is not None}
    if len(dims) > 1:
        raise UsageError(f"the sources' transition models predict different state dims: {sorted(dims)}")
    return sources


def source_friction(folder: Path) -> float | None:
    """The friction a source was trained at (its model_card.json's "friction"), or None without a card."""
    card = Path(folder) / "model_card.json"
    if not card.is_file():
        return None
    try:
        return float(json.loads(card.read_text())["friction"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise UsageError(f"{card}: no readable friction ({type(err).__name__}: {err})") from None

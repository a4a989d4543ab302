"""The worked examples of docs/carol.md (docs/examples/*.py) run end to end with tiny budgets: the docs' code is
this test's code."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"


def example(name: str) -> ModuleType:
    """docs/examples/<name>.py as a module (its folder on sys.path, as when run as a script)."""
    if str(EXAMPLES) not in sys.path:
        sys.path.insert(0, str(EXAMPLES))
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_pendulum_td3_orders_the_weights_and_pairs_sk_by_seed() -> None:
    td3 = example("pendulum_td3")
    out = td3.main(source_steps=300, adapt_steps=600, eval_seeds=range(1000, 1003))
    low_g = [out["weights"][g][0] for g in sorted(td3.TARGET_G)]  # the weight of the g = 4 source
    assert all(a > b for a, b in zip(low_g, low_g[1:], strict=False)), low_g
    assert all(np.isclose(w.sum(), 1.0) for w in out["weights"].values())
    assert all(ev.seeds == out["carol_plus"].seeds == (1000, 1001, 1002) for ev in out["sk"].values())


def test_pendulum_ppo_runs_and_pairs_sk_by_seed(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # the example saves adapted.zip in the working folder
    out = example("pendulum_ppo").main(source_steps=64, iterations=1, eval_seeds=range(1000, 1002))
    assert np.isclose(out["weights"].sum(), 1.0) and (tmp_path / "adapted.zip").is_file()
    assert all(ev.seeds == out["carol"].seeds == (1000, 1001) for ev in out["sk"].values())


def test_cartpole_dqn_runs_and_pairs_sk_by_seed() -> None:
    out = example("cartpole_dqn").main(source_steps=200, adapt_steps=300, eval_seeds=range(1000, 1003))
    assert np.isclose(out["weights"].sum(), 1.0)
    assert all(ev.seeds == out["carol"].seeds == (1000, 1001, 1002) for ev in out["sk"].values())

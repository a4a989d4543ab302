"""SWAE weight files: one .npz (JSON header with format_version, config and metadata + the float32 state dict),
read with `allow_pickle=False` and checked against the config's expected shapes (no torch needed);
the shipped file (`SHIPPED_WEIGHTS`); the code fingerprint (`encoder_fingerprint`).

`save_weights` and `load_net` use the torch model (`offroad_sim.terrain_code.network`); `load_weights` and
`encoder_fingerprint` are numpy only, so the env's inference path never imports torch.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim.constants import POLICIES_DIR
from offroad_sim.terrain_code.network import SWAEConfig

SHIPPED_DIR = POLICIES_DIR / "swae"
"""Folder of the shipped encoder: weights `swae.npz` and `model_card.json`."""

SHIPPED_WEIGHTS = SHIPPED_DIR / "swae.npz"
"""The weights the env loads by default."""

FORMAT_VERSION = 2
"""Version of the .npz weight layout written by `save_weights` (2: PCA-initialised residual SWAE)."""

TRAINING_ONLY_PREFIXES = ("decoder_mlp.", "roughness_head.")
"""State-dict entries that do not affect `SWAEEncoder.encode` (decoder and roughness head)."""


class SWAEWeightsError(OSError):
    """A weights file is missing, unreadable, corrupted or does not match the model; names the file."""


def save_weights(path: str | Path, net: Any, metadata: dict[str, Any] | None = None) -> None:
    """Write the model's config, float32 state dict and `metadata` (JSON-able) to one .npz file."""
    state = {f"state/{k}": v.detach().cpu().numpy().astype(np.float32) for k, v in net.state_dict().items()}
    header = {"format_version": FORMAT_VERSION, "config": net.config.to_dict(), "metadata": metadata or {}}
    path = Path(path)
    with open(path, "wb") as f:
        np.savez(f, header=np.array(json.dumps(header, sort_keys=True)), **state)


def load_weights(path: str | Path) -> tuple[SWAEConfig, dict[str, np.ndarray], dict[str, Any]]:
    """(config, state dict as float32 numpy arrays, metadata) from a file written by `save_weights`.

    Raises SWAEWeightsError naming the file when it is missing, not a valid weights file, or inconsistent.
    """
    path = Path(path)
    if not path.is_file():
        raise SWAEWeightsError(f"SWAE weights file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as f:
            header = json.loads(str(f["header"][()]))
            state = {k[len("state/") :]: np.asarray(f[k], dtype=np.float32) for k in f.files if k.startswith("state/")}
        if header.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"format_version {header.get('format_version')!r}, expected {FORMAT_VERSION}")
        config = SWAEConfig(**header["config"])
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise SWAEWeightsError(f"cannot read SWAE weights file {path}: {type(exc).__name__}: {exc}") from exc
    expected = expected_shapes(config)
    got = {k: tuple(v.shape) for k, v in state.items()}
    if got != expected:
        bad = sorted(set(expected) ^ set(got) | {k for k in expected.keys() & got.keys() if expected[k] != got[k]})
        raise SWAEWeightsError(f"SWAE weights file {path} does not match its config; bad entries: {bad[:5]}")
    if not all(np.isfinite(v).all() for v in state.values()):
        raise SWAEWeightsError(f"SWAE weights file {path} holds non-finite weights")
    return config, state, header.get("metadata", {})


def expected_shapes(config: SWAEConfig) -> dict[str, tuple[int, ...]]:
    """State-dict entry -> shape of the torch SWAE with `config` (the torch module's names and layouts)."""
    c1, c2 = config.res_channels
    d, hdn, p = config.latent_dim, config.decoder_hidden, config.pixels
    return {
        "pca_mean": (p,),
        "pca_components": (d, p),
        "pca_std": (d,),
        "gain": (d,),
        "res_conv.0.weight": (c1, 1, 4, 4),
        "res_conv.0.bias": (c1,),
        "res_conv.2.weight": (c2, c1, 2, 2),
        "res_conv.2.bias": (c2,),
        "res_fc.weight": (d, config.residual_features),
        "res_fc.bias": (d,),
        **({"res_texture.weight": (d, 4)} if config.texture_features else {}),
        "decoder_mlp.0.weight": (hdn, d),
        "decoder_mlp.0.bias": (hdn,),
        "decoder_mlp.2.weight": (hdn, hdn),
        "decoder_mlp.2.bias": (hdn,),
        "decoder_mlp.4.weight": (p, hdn),
        "decoder_mlp.4.bias": (p,),
        "roughness_head.0.weight": (64, d),
        "roughness_head.0.bias": (64,),
        "roughness_head.2.weight": (config.roughness_blocks**2, 64),
        "roughness_head.2.bias": (config.roughness_blocks**2,),
    }


def load_net(path: str | Path) -> Any:
    """The torch SWAE (encoder and decoder) stored in a weights file, in eval mode."""
    from offroad_sim.terrain_code.torch_model import net_from_state  # torch only when the net is asked for

    config, state, _ = load_weights(path)
    return net_from_state(config, state)


def encoder_fingerprint(state: dict[str, np.ndarray]) -> str:
    """sha256 (hex) of the tensors that determine the codes: the state dict without the training-only decoder
    and roughness head, so a decoder refit keeps the fingerprint and any change of the codes changes it."""
    digest = hashlib.sha256()
    for name in sorted(state):
        if not name.startswith(TRAINING_ONLY_PREFIXES):
            digest.update(name.encode())
            digest.update(np.ascontiguousarray(state[name], dtype=np.float32).tobytes())
    return digest.hexdigest()

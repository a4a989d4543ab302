"""Training of the SWAE (`train_swae`): a joint phase on the full loss, then optionally a decoder-only refit
with the encoder frozen (the codes, and so the env's observations, do not change); the kind-balanced
reconstruction weights (`kind_balance_weights`). Torch is imported when training starts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from offroad_sim.terrain_code.losses import reconstruction_loss, roughness_target, swae_loss
from offroad_sim.terrain_code.network import SWAEConfig

if TYPE_CHECKING:
    import torch

    from offroad_sim.terrain_code.torch_model import SWAENet

EpochCallback = Callable[[int, dict[str, Any], "SWAENet"], object]
"""`callback(epoch, history entry, net in eval mode)` of `train_swae`; a dict it returns joins the entry."""
StepLoss = Callable[["torch.Tensor", "torch.Tensor | None"], "tuple[torch.Tensor, dict[str, float]]"]
"""(batch indices, batch weights or None) -> (loss, its terms) of one optimiser step."""


def kind_balance_weights(
    labels: np.ndarray, baseline_mse: dict[int, float], relative: dict[int, float], power: float
) -> np.ndarray:
    """Per-patch loss weights (N,) float32, mean 1: (relative error of the kind)^power / baseline MSE of the kind.

    `baseline_mse[k]` is kind k's PCA-16 MSE, `relative[k]` its current MSE divided by that; power 0 gives
    the fixed balance (every kind's error counted relative to PCA-16).
    """
    w = np.array([relative[int(k)] ** power / baseline_mse[int(k)] for k in labels], dtype=np.float64)
    return (w / w.mean()).astype(np.float32)


def train_swae(
    patches: np.ndarray,
    config: SWAEConfig | None = None,
    epochs: int = 20,
    batch_size: int = 256,
    lr: float = 1e-3,
    lam: float = 0.1,
    n_projections: int = 64,
    l1_weight: float = 0.0,
    roughness_weight: float = 0.0,
    seed: int = 0,
    progress: bool = False,
    callback: EpochCallback | None = None,
    labels: np.ndarray | None = None,
    balance_power: float = 0.0,
    decoder_epochs: int = 0,
    decoder_lr: float = 3e-4,
) -> tuple[SWAENet, list[dict[str, Any]]]:
    """Train a SWAE on (N, rows, cols) patches in metres; returns (net in eval mode, per-epoch mean terms).

    The PCA part is fit on `patches` first (frozen afterwards); the gain, the residual branches and the
    roughness head are trained with Adam and a cosine learning-rate decay to 5% of `lr`. Every random draw
    (initialisation, shuffling, prior samples, projection directions) comes from generators seeded by
    `seed`, so a run is reproducible on the same machine and library versions. `callback(epoch, terms, net)`
    runs after each epoch (net in eval mode; it is put back in training mode afterwards); if it returns a
    dict, that dict is merged into the epoch's history entry.

    `labels` (N,) ints (terrain kind of each patch), if given, turn on the kind-balanced reconstruction
    loss: each patch's MSE is weighted by 1 / (PCA-16 training MSE of its kind), normalised to mean 1, i.e.
    the loss is the sum over kinds of each kind's error *relative to PCA-16*. Without it the rock kind
    (about 9x the PCA error of concrete) dominates the gradient and the smooth kinds are traded away.
    Labels are used by the loss only; the encoder never sees them. `balance_power` p > 0 makes the balance
    adaptive (`_KindBalance`): the kinds furthest behind PCA-16 get the most gradient (p = 0: fixed balance).

    `decoder_epochs` > 0 adds a second phase after the `epochs` joint ones (`_refit_decoder`): the encoder
    is frozen (the codes, and everything the env sees, stay as the joint phase left them) and only the
    decoder's MLP h is refit, with a fresh Adam at `decoder_lr`. History entries carry "phase": "joint" or
    "decoder"; epochs are numbered across both.
    """
    config = config or SWAEConfig()
    from offroad_sim.terrain_code.torch_model import build_net

    net = build_net(config, seed, patches)
    run = _Run.start(net, patches, batch_size, seed, callback)
    if labels is not None:
        run.balance = _KindBalance(net, run.data, np.asarray(labels), balance_power, seed)
    rough = _roughness_targets(patches, config, roughness_weight)

    def joint_loss(idx: torch.Tensor, weights: torch.Tensor | None) -> tuple[torch.Tensor, dict[str, float]]:
        r = None if rough is None else rough[idx]
        return swae_loss(net, run.data[idx], lam, n_projections, l1_weight, run.gen, r, roughness_weight, weights)

    run.open_bar(progress, epochs + decoder_epochs)
    run.phase("joint", epochs, [p for p in net.parameters() if p.requires_grad], lr, joint_loss)
    if decoder_epochs > 0:
        _refit_decoder(run, decoder_epochs, decoder_lr, l1_weight)
    return run.finish()


def _roughness_targets(patches: np.ndarray, config: SWAEConfig, weight: float) -> torch.Tensor | None:
    """The roughness head's targets (N, blocks^2) of `patches` in metres; None when the head is off (weight 0)."""
    import torch

    if weight <= 0:
        return None
    return torch.from_numpy(roughness_target(patches, config.roughness_blocks, config.roughness_range))


@dataclass
class _Run:
    """What the phases of one `train_swae` run share: the net, the scaled patches, the shuffling generator
    (seed + 1), the kind balance, the progress bar and the history."""

    net: SWAENet
    data: torch.Tensor
    gen: torch.Generator
    batch_size: int
    callback: EpochCallback | None
    balance: _KindBalance | None = None
    bar: Any = None
    history: list[dict[str, Any]] = field(default_factory=list)

    @property
    def steps_per_epoch(self) -> int:
        return max(1, len(self.data) // self.batch_size)

    @classmethod
    def start(
        cls, net: SWAENet, patches: np.ndarray, batch_size: int, seed: int, callback: EpochCallback | None
    ) -> _Run:
        """A run on (N, rows, cols) `patches` in metres (divided by the net's input_scale)."""
        import torch

        data = torch.from_numpy(np.ascontiguousarray(patches, dtype=np.float32)) / net.config.input_scale
        return cls(net, data, torch.Generator().manual_seed(seed + 1), batch_size, callback)

    def open_bar(self, progress: bool, epochs: int) -> None:
        """A tqdm bar over `epochs` epochs' batches when `progress` is set."""
        if progress:
            from tqdm import tqdm

            self.bar = tqdm(total=epochs * self.steps_per_epoch, desc="train SWAE", unit="batch")

    def phase(
        self, phase: str, n_epochs: int, params: list[torch.nn.Parameter], rate: float, step_loss: StepLoss
    ) -> None:
        """`n_epochs` epochs of Adam on `params` at `rate`, cosine decay to 5%; `step_loss(batch indices,
        batch weights or None)` gives (loss, terms)."""
        import torch

        opt = torch.optim.Adam(params, lr=rate)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(
            opt, T_max=max(1, n_epochs * self.steps_per_epoch), eta_min=0.05 * rate
        )
        for epoch in range(n_epochs):
            weights = None if self.balance is None else self.balance.weights(refresh=epoch > 0)
            self.net.train()
            order = torch.randperm(len(self.data), generator=self.gen)
            sums = self._epoch(phase, order, weights, step_loss, opt, sched)
            self._record(phase, sums)

    def _epoch(
        self,
        phase: str,
        order: torch.Tensor,
        weights: torch.Tensor | None,
        step_loss: StepLoss,
        opt: torch.optim.Optimizer,
        sched: torch.optim.lr_scheduler.LRScheduler,
    ) -> dict[str, float]:
        """One epoch's optimiser steps over the shuffled `order`; the sums of each loss term."""
        sums: dict[str, float] = {}
        for step in range(self.steps_per_epoch):
            idx = order[step * self.batch_size : (step + 1) * self.batch_size]
            loss, terms = step_loss(idx, None if weights is None else weights[idx])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v
            if self.bar is not None:
                self.bar.update()
                if step % 20 == 0:
                    self.bar.set_postfix(phase=phase, epoch=len(self.history) + 1, mse=f"{terms['mse']:.5f}")
        return sums

    def _record(self, phase: str, sums: dict[str, float]) -> None:
        """Append the epoch's mean terms to the history; run the callback and merge what it returns."""
        self.history.append(
            {"epoch": len(self.history) + 1, "phase": phase, **{k: v / self.steps_per_epoch for k, v in sums.items()}}
        )
        if self.callback is not None:
            extra = self.callback(len(self.history), self.history[-1], self.net.eval())
            if isinstance(extra, dict):
                self.history[-1].update(extra)

    def finish(self) -> tuple[SWAENet, list[dict[str, Any]]]:
        """Close the bar; (net in eval mode, history)."""
        if self.bar is not None:
            self.bar.close()
        return self.net.eval(), self.history


def _refit_decoder(run: _Run, epochs: int, rate: float, l1_weight: float) -> None:
    """The decoder phase of `train_swae`: the encoder frozen, only the decoder's MLP h refit to the codes the
    joint phase left, with the (balanced) reconstruction loss alone, a fresh Adam at `rate` (below the joint
    phase's: a fresh Adam's first steps at its initial rate undo part of the fit) and cosine decay to 5%."""
    import torch

    net, data = run.net, run.data
    net.eval()
    with torch.no_grad():
        codes = torch.cat([net.encode(data[i : i + 4096]) for i in range(0, len(data), 4096)])
    if run.balance is not None:
        run.balance.codes = codes

    def decoder_loss(idx: torch.Tensor, weights: torch.Tensor | None) -> tuple[torch.Tensor, dict[str, float]]:
        return reconstruction_loss(net.decode(codes[idx]), data[idx], l1_weight, weights)

    decoder_params = {id(p) for p in net.decoder_mlp.parameters()}
    frozen = [p for p in net.parameters() if p.requires_grad and id(p) not in decoder_params]
    for p in frozen:
        p.requires_grad_(False)
    run.phase("decoder", epochs, list(net.decoder_mlp.parameters()), rate, decoder_loss)
    for p in frozen:
        p.requires_grad_(True)


class _KindBalance:
    """Per-patch weights of the kind-balanced reconstruction loss (see `train_swae`)."""

    def __init__(self, net: Any, data: Any, labels: np.ndarray, power: float, seed: int) -> None:
        import torch

        self.net, self.data, self.labels, self.power = net, data, labels, power
        self.codes: torch.Tensor | None = None  # set in the decoder phase: the frozen codes, so probes skip the encoder
        with torch.no_grad():
            err0 = ((net(data)[1] - data) ** 2).flatten(1).mean(dim=1).numpy()  # at initialisation: PCA-16
        self.baseline = {int(k): float(err0[labels == k].mean()) for k in np.unique(labels)}
        rng = np.random.default_rng(seed + 2)
        self.probe = {
            k: torch.from_numpy(np.sort(rng.permutation(np.flatnonzero(labels == k))[:2000])) for k in self.baseline
        }
        self._weights = self._compute({k: 1.0 for k in self.baseline})

    def _compute(self, relative: dict[int, float]) -> Any:
        import torch

        return torch.from_numpy(kind_balance_weights(self.labels, self.baseline, relative, self.power))

    def weights(self, refresh: bool) -> Any:
        """The current weights (N,); with `refresh` and power > 0, first re-measured on the probe."""
        import torch

        if refresh and self.power > 0:
            self.net.eval()
            with torch.no_grad():
                relative = {}
                for k, i in self.probe.items():
                    recon = self.net.decode(self.codes[i]) if self.codes is not None else self.net(self.data[i])[1]
                    relative[k] = float(((recon - self.data[i]) ** 2).mean()) / self.baseline[k]
            self._weights = self._compute(relative)
        return self._weights

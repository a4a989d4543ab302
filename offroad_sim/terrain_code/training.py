"""Training of the SWAE (`train_swae`): a joint phase on the full loss, then optionally a decoder-only refit
with the encoder frozen (the codes, and so the env's observations, do not change); the kind-balanced
reconstruction weights (`kind_balance_weights`). Torch is imported when training starts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from offroad_sim.terrain_code.losses import reconstruction_loss, roughness_target, swae_loss
from offroad_sim.terrain_code.network import SWAEConfig, build_net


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
    callback: Any = None,
    labels: np.ndarray | None = None,
    balance_power: float = 0.0,
    decoder_epochs: int = 0,
    decoder_lr: float = 3e-4,
) -> tuple[Any, list[dict[str, float]]]:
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
    Labels are used by the loss only; the encoder never sees them.

    `balance_power` p > 0 makes the balance adaptive: before every epoch each kind's weight becomes
    (1 / PCA-16 MSE of the kind) x (its current training MSE / its PCA-16 MSE)^p, measured on a fixed probe
    of up to 2000 training patches per kind, so the kinds furthest behind PCA-16 get the most gradient (a
    soft minimax over kinds; p = 0 is the fixed balance).

    `decoder_epochs` > 0 adds a second phase after the `epochs` joint ones: the encoder is frozen (so the
    codes, and everything the env sees, stay exactly as the joint phase left them) and only the decoder's
    MLP h is refit to those codes with the (balanced) reconstruction loss alone, with a fresh Adam at
    `decoder_lr` (below `lr`: a fresh Adam's first steps at the joint phase's initial rate undo part of the
    fit) and cosine decay to 5%. History entries carry "phase": "joint" or "decoder"; epochs are numbered across both.
    """
    import torch

    config = config or SWAEConfig()
    net = build_net(config, seed, patches)
    data = torch.from_numpy(np.ascontiguousarray(patches, dtype=np.float32)) / config.input_scale
    rough_all = None
    if roughness_weight > 0:
        rough_all = torch.from_numpy(roughness_target(patches, config.roughness_blocks, config.roughness_range))
    balance = None if labels is None else _KindBalance(net, data, np.asarray(labels), balance_power, seed)
    gen = torch.Generator().manual_seed(seed + 1)
    steps_per_epoch = max(1, len(data) // batch_size)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=(epochs + decoder_epochs) * steps_per_epoch, desc="train SWAE", unit="batch")
    history: list[dict[str, float]] = []

    def run_phase(phase: str, n_epochs: int, params: list, rate: float, step_loss: Any) -> None:
        opt = torch.optim.Adam(params, lr=rate)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, n_epochs * steps_per_epoch),
                                                           eta_min=0.05 * rate)
        for epoch in range(n_epochs):
            weights = None if balance is None else balance.weights(refresh=epoch > 0)
            net.train()
            order = torch.randperm(len(data), generator=gen)
            sums: dict[str, float] = {}
            for step in range(steps_per_epoch):
                idx = order[step * batch_size:(step + 1) * batch_size]
                loss, terms = step_loss(idx, None if weights is None else weights[idx])
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + v
                if bar is not None:
                    bar.update()
                    if step % 20 == 0:
                        bar.set_postfix(phase=phase, epoch=len(history) + 1, mse=f"{terms['mse']:.5f}")
            history.append({"epoch": len(history) + 1, "phase": phase,
                            **{k: v / steps_per_epoch for k, v in sums.items()}})
            if callback is not None:
                extra = callback(len(history), history[-1], net.eval())
                if isinstance(extra, dict):
                    history[-1].update(extra)

    def joint_loss(idx: torch.Tensor, weights: torch.Tensor | None) -> tuple[torch.Tensor, dict[str, float]]:
        rough = rough_all[idx] if rough_all is not None else None
        return swae_loss(net, data[idx], lam, n_projections, l1_weight, gen, rough, roughness_weight, weights)

    run_phase("joint", epochs, [p for p in net.parameters() if p.requires_grad], lr, joint_loss)
    if decoder_epochs > 0:
        net.eval()
        with torch.no_grad():
            codes = torch.cat([net.encode(data[i:i + 4096]) for i in range(0, len(data), 4096)])
        if balance is not None:
            balance.codes = codes

        def decoder_loss(idx: torch.Tensor, weights: torch.Tensor | None) -> tuple[torch.Tensor, dict[str, float]]:
            return reconstruction_loss(net.decode(codes[idx]), data[idx], l1_weight, weights)

        decoder_params = {id(p) for p in net.decoder_mlp.parameters()}
        frozen = [p for p in net.parameters() if p.requires_grad and id(p) not in decoder_params]
        for p in frozen:
            p.requires_grad_(False)
        run_phase("decoder", decoder_epochs, list(net.decoder_mlp.parameters()), decoder_lr, decoder_loss)
        for p in frozen:
            p.requires_grad_(True)
    if bar is not None:
        bar.close()
    return net.eval(), history


class _KindBalance:
    """Per-patch weights of the kind-balanced reconstruction loss (see `train_swae`)."""

    def __init__(self, net: Any, data: Any, labels: np.ndarray, power: float, seed: int) -> None:
        import torch

        self.net, self.data, self.labels, self.power = net, data, labels, power
        self.codes = None  # set in the decoder phase: the frozen codes, so probes skip the encoder
        with torch.no_grad():
            err0 = ((net(data)[1] - data) ** 2).flatten(1).mean(dim=1).numpy()  # at initialisation: PCA-16
        self.baseline = {int(k): float(err0[labels == k].mean()) for k in np.unique(labels)}
        rng = np.random.default_rng(seed + 2)
        self.probe = {k: torch.from_numpy(np.sort(rng.permutation(np.flatnonzero(labels == k))[:2000]))
                      for k in self.baseline}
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

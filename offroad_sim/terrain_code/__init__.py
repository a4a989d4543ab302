"""The terrain code: footprint patch -> 16-d code in [-1, 1], obs[0:16] (docs/swae.md).

This face re-exports the inference API, what the env and users need (numpy only, no torch import):
`CODE_DIM`, `TerrainEncoder`, `BlockStatsEncoder`, `SWAEEncoder`, `SWAEWeightsError`, `load_shipped_encoder`.
The modules, one job each:

- `base`: the `TerrainEncoder` protocol, `CODE_DIM`, the fixed `BlockStatsEncoder` baseline.
- `inference`: `SWAEEncoder`, the trained encoder in numpy; `load_shipped_encoder` (policies/swae/swae.npz).
- `weights`: the .npz weight format (save / load / shape check), shipped paths, the code fingerprint.
- `network`: `SWAEConfig`, the texture features.
- `torch_model`: `SWAENet`, the torch encoder + decoder, and `build_net`, `reconstruct`, `net_from_state` (the one
  module here that imports torch on import).
- `losses`: prior samples, sliced Wasserstein distance, reconstruction loss, roughness target.
- `training`: `train_swae` (joint phase + decoder refit) and the kind-balanced loss weights.
- `data`: footprint datasets on seeded terrains, their splits and cache.
- `baselines`: PCA-16, k-NN and logistic regression (numpy).
- `evaluation`: held-out figures of a weights file (`evaluate`) and the reconstruction figure.

Training and evaluation import torch when they run; the command line is offroad_sim/cli/encoder.py
(`python -m offroad_sim.encoder {train,evaluate}`).
"""

from offroad_sim.terrain_code.base import CODE_DIM, BlockStatsEncoder, TerrainEncoder
from offroad_sim.terrain_code.inference import SWAEEncoder, load_shipped_encoder
from offroad_sim.terrain_code.weights import SWAEWeightsError

__all__ = ["CODE_DIM", "BlockStatsEncoder", "SWAEEncoder", "SWAEWeightsError", "TerrainEncoder", "load_shipped_encoder"]

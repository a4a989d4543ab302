"""The changing-ground benchmark (`python -m offroad_sim.online`): online, quality-aware and whole-strategy CARoL
against plain CARoL, PD, each SK and an oracle switcher, on targets whose friction changes under the car.

- `protocol`: the targets, methods, settings (`OnlineConfig`), reset-seed phases and the unit files.
- `policies`: the evaluation-only methods as (env, policy) pairs, and the per-step trace they leave.
- `latency`: steps after a friction change until the weight crosses to the new side.
- `runner`: one unit (target, method, pipeline seed) -> one JSON file; a plan of them, resumable.
- `summary`: the flat summary rows, paired Student-t claims with verdicts, the weight-trace plot.
- `eta`: the quality weights' eta, chosen on the training targets.
"""

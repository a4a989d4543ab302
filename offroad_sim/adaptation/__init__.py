"""Held-out adaptation of CARoL sources on OffroadNav (`python -m offroad_sim.adapt`), one seed at a time.

- `config`: `AdaptConfig` (what a run depends on); no heavy imports.
- `context`: steps 1-2, context trials on the target -> prediction errors -> similarity weights (the one
  weights pipeline, also behind `python -m offroad_sim.context weights`).
- `methods`: the compared methods (CARoL, CARoL+, PD, LfS) as typed `Method`s.
- `pipeline`: steps 3-4 and the whole seed (`run_pipeline` -> `SeedResult`), one result part file per unit.
- `report`: Markdown tables, episodes CSV and learning curves of the seeds.
"""

"""CARoL sources on OffroadNav: a trained policy plus its transition model, published with a model card.

- `context_data`: (s, a, s') collection on the env, and what the context models predict.
- `export`: publish a trained PPO model as a source (fit its transition model, evaluate, write the card).
- `loading`: load source folders checked against the env's spaces (the artifact checks of every CLI).
"""

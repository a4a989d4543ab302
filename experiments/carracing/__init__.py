"""The paper's CarRacing experiment: CarRacing-v3 with the road friction as the task (docs/results/carracing.md)."""

"""The paper's LunarLander experiment (Sec. V-B) with carol/: sources, context weights, adaptation comparison.

The task env (gravity x constant wind, box2d extra) is :mod:`experiments.lunarlander.env`. Run
``python -m experiments.lunarlander --help``; docs/results/lunarlander.md has the commands and results.
"""

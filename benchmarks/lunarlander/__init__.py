"""The paper's LunarLander experiment (Sec. V-B) with carol/: sources, context weights, adaptation comparison.

Run ``python -m benchmarks.lunarlander --help``; docs/results/lunarlander.md has the commands and results.
"""

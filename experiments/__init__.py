"""Experiments: each subfolder reproduces one of the paper's experiments, with its own CLI
(``python -m experiments.<name> --help``), task env and reports; docs/results/ holds what they produced.

An experiment builds on carol/ (the CARoL library) and runkit/ (CLI checks, run folders, provenance) and
imports nothing of offroad_sim/ or terrains/; carol/ never imports an experiment. benchmarks/ keeps the small
scripts that measure one thing and print JSON.
"""

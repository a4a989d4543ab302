#!/bin/bash
# Writes the session-27 (75e1948) versions of the modules session 28 changed beside this script, under *_old
# names and importing each other, for the bitwise comparisons here. Run from the repository root.
here=benchmarks/results/env_throughput/scratch_s28
git show 75e1948:offroad_sim/footprint.py > $here/footprint_old.py
git show 75e1948:offroad_sim/readout.py | sed 's/^from offroad_sim.footprint import footprint_of/from footprint_old import footprint_of/' > $here/readout_old.py
git show 75e1948:offroad_sim/terrain_code/inference.py > $here/inference_old.py
git show 75e1948:offroad_sim/vehicle.py > $here/vehicle_old.py
git show 75e1948:terrains/generators.py > $here/generators_old.py
git show 75e1948:offroad_sim/env.py | sed -e 's/^from offroad_sim.readout import /from readout_old import /' \
    -e 's/^from offroad_sim.vehicle import /from vehicle_old import /' > $here/env_old.py

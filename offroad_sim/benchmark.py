"""`python -m offroad_sim.benchmark`: the command lives in offroad_sim/cli/benchmark.py (see its --help)."""

from offroad_sim.cli.benchmark import main

if __name__ == "__main__":
    main()

"""`python -m offroad_sim.benchmark`: its parser in offroad_sim/cli/benchmark.py (see --help), its work in
offroad_sim.adaptation.benchmark."""

from offroad_sim.cli.benchmark import main

if __name__ == "__main__":
    main()

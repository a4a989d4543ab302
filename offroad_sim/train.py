"""`python -m offroad_sim.train`: the command lives in offroad_sim/cli/train.py (see its --help)."""

from offroad_sim.cli.train import main

if __name__ == "__main__":
    main()

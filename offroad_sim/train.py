"""`python -m offroad_sim.train`: its parser in offroad_sim/cli/train.py (see --help), its work in
offroad_sim.training.loop.train."""

from offroad_sim.cli.train import main

if __name__ == "__main__":
    main()

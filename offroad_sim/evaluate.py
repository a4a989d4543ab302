"""`python -m offroad_sim.evaluate`: its parser in offroad_sim/cli/evaluate.py (see --help), its work in
offroad_sim.evaluation."""

from offroad_sim.cli.evaluate import main

if __name__ == "__main__":
    main()

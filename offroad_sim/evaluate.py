"""`python -m offroad_sim.evaluate`: the command lives in offroad_sim/cli/evaluate.py (see its --help)."""

from offroad_sim.cli.evaluate import main

if __name__ == "__main__":
    main()

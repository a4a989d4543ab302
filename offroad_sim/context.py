"""`python -m offroad_sim.context`: its parser in offroad_sim/cli/context.py (see --help), its work in
offroad_sim.adaptation.weights_table."""

from offroad_sim.cli.context import main

if __name__ == "__main__":
    main()

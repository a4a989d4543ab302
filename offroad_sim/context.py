"""`python -m offroad_sim.context`: the command lives in offroad_sim/cli/context.py (see its --help)."""

from offroad_sim.cli.context import main

if __name__ == "__main__":
    main()

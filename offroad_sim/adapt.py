"""`python -m offroad_sim.adapt`: the command lives in offroad_sim/cli/adapt.py (see its --help)."""

from offroad_sim.cli.adapt import main

if __name__ == "__main__":
    main()

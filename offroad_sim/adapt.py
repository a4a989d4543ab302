"""`python -m offroad_sim.adapt`: its parser in offroad_sim/cli/adapt.py (see --help), its work in
offroad_sim.adaptation.run.adapt."""

from offroad_sim.cli.adapt import main

if __name__ == "__main__":
    main()

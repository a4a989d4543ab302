"""`python -m offroad_sim.view`: the command lives in offroad_sim/cli/view.py (see its --help)."""

from offroad_sim.cli.view import main

if __name__ == "__main__":
    main()

"""`python -m offroad_sim.view`: its parser in offroad_sim/cli/view.py (see --help), its work in
offroad_sim.evaluation and offroad_sim.render."""

from offroad_sim.cli.view import main

if __name__ == "__main__":
    main()

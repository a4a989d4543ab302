"""`python -m offroad_sim.encoder {train,evaluate}`: the command lives in offroad_sim/cli/encoder.py (see its
--help); the terrain encoder itself in offroad_sim/terrain_code/."""

from offroad_sim.cli.encoder import main

if __name__ == "__main__":
    main()

"""Export a terrain preset's heightfield as a mesh file (glb, obj or ply) through trimesh.

    python -m terrains.export --terrain rock --seed 3 rock3.glb [--stride 1] [--force]

Vertices are world metres in MuJoCo's heightfield convention (see terrains.mesh), with vertex colours by
terrain kind and height. Every argument is checked before any work starts (bad input: one line
`error: ...`, exit code 2); an existing file is kept unless --force.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_int
from runkit.errors import UsageError, fail
from terrains.mesh import terrain_mesh
from terrains.presets import PRESETS, get_preset

FORMATS = (".glb", ".obj", ".ply")
"""File extensions trimesh writes here (binary glTF, Wavefront OBJ, binary PLY)."""


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m terrains.export", description=__doc__)
    parser.add_argument("out", type=Path, help=f"output file; the extension picks the format: {', '.join(FORMATS)}")
    parser.add_argument("--terrain", required=True, help=f"terrain preset: {', '.join(PRESETS)}")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="geometry seed, a non-negative integer")
    parser.add_argument(
        "--stride",
        type=positive_int,
        default=1,
        help="keep every STRIDE-th heightfield row and column (1: full resolution, "
        "0.05 m; 4 gives a 0.2 m grid with 1/16 of the triangles)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    return parser


def export(terrain: str, seed: int, out: Path, stride: int = 1) -> Path:
    """Write the mesh of preset `terrain` with geometry `seed` to `out` (format from its extension)."""
    mesh = terrain_mesh(get_preset(terrain).spec(seed=seed), stride=stride).to_trimesh()
    out.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(out)
    return out


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        if args.terrain not in PRESETS:
            raise UsageError(f"unknown terrain {args.terrain!r}; choose one of: {', '.join(PRESETS)}")
        check_output_file(args.out, "OUT", args.force, suffixes=FORMATS)
        try:
            export(args.terrain, args.seed, args.out, args.stride)
        except OSError as err:  # e.g. the disk filled up or the folder changed since the check
            raise UsageError(f"OUT {args.out}: cannot write it: {err.strerror or err}") from None
    except UsageError as err:
        fail(str(err))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""Export a terrain preset's heightfield as a mesh file (glb, obj or ply) through trimesh.

    python -m terrains.export --terrain rock --seed 3 rock3.glb [--stride 1] [--force]

Vertices are world metres in MuJoCo's heightfield convention (see terrains.mesh), with vertex colours by
terrain kind and height. An existing file is kept unless --force; bad arguments exit with code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn

from terrains.mesh import terrain_mesh
from terrains.presets import PRESETS, get_preset

FORMATS = (".glb", ".obj", ".ply")
"""File extensions trimesh writes here (binary glTF, Wavefront OBJ, binary PLY)."""


def _fail(message: str) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m terrains.export",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("out", type=Path, help=f"output file; the extension picks the format: {', '.join(FORMATS)}")
    parser.add_argument("--terrain", required=True, help=f"terrain preset: {', '.join(PRESETS)}")
    parser.add_argument("--seed", type=int, default=0, help="geometry seed, a non-negative integer (default 0)")
    parser.add_argument(
        "--stride",
        type=int,
        default=1,
        help="keep every STRIDE-th heightfield row and column (default 1: full resolution, "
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
    if args.terrain not in PRESETS:
        _fail(f"unknown terrain {args.terrain!r}; choose one of: {', '.join(PRESETS)}")
    if args.seed < 0:
        _fail(f"--seed must be non-negative, got {args.seed}")
    if args.stride < 1:
        _fail(f"--stride must be a positive integer, got {args.stride}")
    if args.out.suffix.lower() not in FORMATS:
        _fail(f"unknown extension {args.out.suffix or '(none)'!r} of {args.out}; use one of: {', '.join(FORMATS)}")
    if args.out.exists() and not args.force:
        _fail(f"{args.out} already exists; pass --force to overwrite it")
    export(args.terrain, args.seed, args.out, args.stride)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

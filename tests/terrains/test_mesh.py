"""Heightmap meshes (terrains.mesh) and the export command (terrains.export)."""

import numpy as np
import pytest
import trimesh

from terrains import TerrainSpec, generate
from terrains.export import main as export_main
from terrains.mesh import grid_indices, heightfield_mesh, terrain_mesh, vertex_colors


@pytest.fixture(scope="module")
def spec() -> TerrainSpec:
    return TerrainSpec(kind="rock", size_x=4.0, size_y=3.0, cell_size=0.05, seed=2)


def test_vertices_follow_the_heightfield_convention(spec):
    heights = generate(spec)
    mesh = terrain_mesh(spec, heights)
    ny, nx = spec.shape
    assert mesh.vertices.shape == (ny * nx, 3) and mesh.faces.shape == (2 * (ny - 1) * (nx - 1), 3)
    i, j = 7, 11  # row i at y = -size_y/2 + i*cell, column j at x = -size_x/2 + j*cell
    assert np.allclose(mesh.vertices[i * nx + j], [-2.0 + j * 0.05, -1.5 + i * 0.05, heights[i, j]])
    assert np.allclose(mesh.vertices[[0, -1], :2], [[-2.0, -1.5], [2.0, 1.5]])


def test_faces_point_up_and_normals_are_unit(spec):
    mesh = terrain_mesh(spec).to_trimesh()
    assert (mesh.face_normals[:, 2] > 0).all()
    assert np.allclose(np.linalg.norm(mesh.vertex_normals, axis=1), 1.0)
    assert len(mesh.vertices) == np.prod(spec.shape), "trimesh keeps the vertex order (process=False)"


def test_stride_decimates_but_keeps_the_extent(spec):
    assert grid_indices(61, 4).tolist()[-2:] == [56, 60]
    assert grid_indices(81, 3)[-1] == 80
    mesh = terrain_mesh(spec, stride=4)
    assert np.allclose(mesh.vertices[:, :2].min(axis=0), [-2.0, -1.5])
    assert np.allclose(mesh.vertices[:, :2].max(axis=0), [2.0, 1.5])
    with pytest.raises(ValueError):
        grid_indices(10, 0)


def test_colours_by_kind_and_height():
    z = np.array([0.0, 0.5, 1.0])
    rock, grass = vertex_colors("rock", z), vertex_colors("grass", z)
    assert rock.dtype == np.uint8 and rock.shape == (3, 4) and (rock[:, 3] == 255).all()
    assert not np.array_equal(rock, grass)
    assert rock[2, :3].sum() > rock[0, :3].sum(), "higher ground is lighter"
    assert (heightfield_mesh(np.zeros((3, 3)), 1.0, 1.0).colors[:, :3] == vertex_colors("", np.zeros(1))[0, :3]).all()


@pytest.mark.parametrize("ext", ["glb", "obj", "ply"])
def test_export_writes_a_loadable_mesh(tmp_path, ext, capsys):
    out = tmp_path / f"rock3.{ext}"
    export_main(["--terrain", "rock", "--seed", "3", "--stride", "8", str(out)])
    loaded = trimesh.load(out, force="mesh")
    assert len(loaded.vertices) == 51 * 51
    assert np.allclose(loaded.bounds[:, :2], [[-10, -10], [10, 10]])


@pytest.mark.parametrize(
    "args, message",
    [
        (["--terrain", "mud", "a.glb"], "choose one of: concrete, grass, rock"),
        (["--terrain", "rock", "a.stl"], "expected a file name ending in one of .glb, .obj, .ply"),
        (["--terrain", "rock", "--stride", "0", "a.ply"], "--stride"),
        (["--terrain", "rock", "--seed", "-1", "a.ply"], "--seed"),
    ],
)
def test_export_rejects_bad_arguments(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        export_main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())


def test_export_refuses_to_overwrite_without_force(tmp_path, capsys):
    out = tmp_path / "g.ply"
    out.write_text("keep me")
    with pytest.raises(SystemExit) as exit_info:
        export_main(["--terrain", "grass", "--stride", "10", str(out)])
    assert exit_info.value.code == 2 and out.read_text() == "keep me"
    export_main(["--terrain", "grass", "--stride", "10", "--force", str(out)])
    assert out.read_bytes().startswith(b"ply")

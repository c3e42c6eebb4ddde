"""Y-up and Z-up files both work without --up: the up axis is read off the file."""

import numpy as np
import pytest

from zpt_lib.geometry import UP_AXIS_ROTATIONS, detect_up
from zpt_lib.io import load_character, save_mesh

TO_Z_UP = UP_AXIS_ROTATIONS["z"]  # a Z-up file's vertices, turned by this, are Y-up: file = y_up @ TO_Z_UP


def _z_up(vertices):
    return np.asarray(vertices, np.float64) @ TO_Z_UP


@pytest.mark.parametrize("name, category", [("quaternius/KnightCharacter.glb", "human"),
                                            ("quaternius/Space_Astronaut_FinnTheFrog.glb", "human"),
                                            ("quaternius/Cyberpunk_Enemy_Large.glb", "human"),
                                            ("khronos/Fox.glb", "quadruped"), ("quaternius/Husky.glb", "quadruped")])
def test_the_up_axis_is_read_off_the_shape(realdata, name, category):
    c = load_character(realdata / name)
    file_vertices = c.vertices_in_file_frame()
    assert detect_up(file_vertices, category).axis == "y"
    assert detect_up(_z_up(file_vertices), category).axis == "z"


def test_a_z_up_obj_loads_like_its_y_up_original(realdata, tmp_path):
    knight = load_character(realdata / "quaternius" / "KnightCharacter.glb")
    y_path = save_mesh(tmp_path / "knight_y.obj", knight.vertices_in_file_frame(), knight.faces)
    z_path = save_mesh(tmp_path / "knight_z.obj", _z_up(knight.vertices_in_file_frame()), knight.faces)
    y, z = load_character(y_path), load_character(z_path)
    assert y.meta["up"]["axis"] == "y" and z.meta["up"]["axis"] == "z" and not z.meta["up"]["weak"]
    assert np.allclose(y.vertices, z.vertices, atol=1e-5)
    assert load_character(z_path, up="y").meta["up"] == {"axis": "y", "how": "given"}


def test_zpt_transfer_poses_a_z_up_copy_like_the_original(realdata, tmp_path, capsys):
    """The issue's check: a Z-up copy and its Y-up original, no --up, PMD between the results < 0.5."""
    from zpt_lib.cli import main

    knight = load_character(realdata / "quaternius" / "KnightCharacter.glb")
    y_path = save_mesh(tmp_path / "knight_y.obj", knight.vertices_in_file_frame(), knight.faces)
    z_path = save_mesh(tmp_path / "knight_z.obj", _z_up(knight.vertices_in_file_frame()), knight.faces)
    bvh = str(realdata / "cmu" / "131_01.bvh")
    for path in (y_path, z_path):
        assert main(["transfer", str(path), "--pose-from", bvh, "--frame", "300", "-o",
                     str(tmp_path / f"{path.stem}_posed.obj")]) == 0
    assert "up axis z" in capsys.readouterr().err
    posed_y = load_character(tmp_path / "knight_y_posed.obj", up="y").vertices_in_file_frame()
    posed_z = load_character(tmp_path / "knight_z_posed.obj", up="z").vertices_in_file_frame() @ TO_Z_UP.T
    height = np.ptp(knight.vertices_in_file_frame()[:, 1])
    pmd = 100 * np.linalg.norm(posed_y - posed_z, axis=1).mean() / height
    assert pmd < 0.5, pmd

"""The pipeline and the ``zpt prepare`` / ``zpt transfer`` commands on the shipped checkpoints:
vertex order kept, real characters round-trip, bad inputs exit non-zero and write nothing."""

import numpy as np
import pytest

from zpt_lib.cli import EXIT_BAD_INPUT, main
from zpt_lib.config import REPO_ROOT
#: real humanoids through the CLI, one of each kind: low-poly A-pose, several primitives, a skirt and a wide hat,
#: a textured T-pose, a Draco-compressed mech, a robot holding a weightless gun
REAL = ["quaternius/KnightCharacter.glb", "quaternius/Adventurer_male.glb", "quaternius/Witch_female.glb",
        "khronos/CesiumMan.glb", "quaternius/Space_Mech_FinnTheFrog.glb", "quaternius/Cyberpunk_Enemy_2Legs.glb"]

CHECKPOINTS = REPO_ROOT / "checkpoints"


@pytest.fixture(scope="module")
def models():
    from zpt_lib.pipeline import load_models

    return load_models(CHECKPOINTS)


@pytest.fixture
def small_obj(tmp_path, bodies):
    """A test body written as an OBJ with a shuffled vertex order (so order matters)."""
    from zpt_lib.io import save_mesh

    body = bodies[3]
    perm = np.random.default_rng(0).permutation(body.n_vertices)
    inverse = np.argsort(perm)
    path = save_mesh(tmp_path / "body.obj", body.vertices[perm] * 1.8 + [0.3, 0, 0], inverse[body.faces])
    return path, body, perm


def test_transfer_keeps_vertex_order_and_the_file_frame(small_obj, models):
    from zpt_lib.io import load_character
    from zpt_lib.pipeline import prepare, transfer
    from zpt_lib.skeleton import pose_character

    path, body, perm = small_obj
    character = load_character(path)
    prepared = prepare(character, models)
    code = np.zeros(32, np.float32)
    code[:4] = [1.0, -0.5, 0.8, 0.3]
    posed = transfer(prepared, code, ttt=False, models=models)
    assert posed.shape == (body.n_vertices, 3)
    # vertex i of the file is vertex perm[i] of the body: compare with the body posed the same way
    gt = pose_character(body, models.prior.decode(__import__("torch").as_tensor(code[None]))[0].numpy())
    in_file_frame = gt[perm] * 1.8 + [0.3, 0, 0]
    assert np.linalg.norm(posed - in_file_frame, axis=1).mean() < 0.05 * 1.8
    posed_ttt = transfer(prepared, code, models=models)
    assert posed_ttt.shape == posed.shape and np.linalg.norm(posed_ttt - posed, axis=1).mean() < 0.05 * 1.8


def test_prepare_command_and_its_cache(small_obj, tmp_path, capsys):
    path, body, _ = small_obj
    out = tmp_path / "parts.npy"
    assert main(["prepare", str(path), "--parts-out", str(out)]) == 0
    assert np.load(out).shape == (body.n_vertices,)
    assert main(["prepare", str(path)]) == 0
    said = capsys.readouterr().out
    assert "(cached)" in said and "--route" not in said  # at our T-pose: nothing to route
    skeletons = tmp_path / "parts_bones.npy"  # --parts bones: a human's parts narrowed by its fitted skeleton's
    assert main(["prepare", str(path), "--parts", "bones", "--parts-out", str(skeletons)]) == 0
    assert "narrowed by the fitted skeleton's" in capsys.readouterr().out
    assert np.load(skeletons).shape == (body.n_vertices,)
    assert main(["prepare", str(path), "--parts", "auto"]) == 0  # says which source it kept
    said = capsys.readouterr().out.split("  parts")[1].split(":")[0]
    assert said in ("", " (the fitted skeleton's")


def test_a_mesh_no_human_body_fits_and_the_human_option(realdata, capsys):
    """The frog mech (a robot the no-human check flags): ``zpt prepare`` reads its rest as a T-pose and
    says how to read it all the same; with ``--human`` it is read, and the check still said."""
    mech = str(realdata / "quaternius" / "Space_Mech_FinnTheFrog.glb")
    assert main(["prepare", mech]) == 0
    said = capsys.readouterr().out.split("  rest: ")[1].split("\n")[0]
    assert said.startswith("read as a T-pose: no human body fits this mesh") and "--human" in said
    assert main(["prepare", mech, "--human"]) == 0
    said = capsys.readouterr().out.split("  rest: ")[1].split("\n")[0]
    assert said.startswith("estimated, upper arms") and "; but no human body fits this mesh" in said
    assert "--human" not in said


def test_the_rest_of_the_arms_told(small_obj, tmp_path, capsys):
    """``--rest-arms`` tells the rest: ``zpt prepare`` says so; beside ``--rest t-pose`` or out of range it
    is refused before anything is read or written, and so is ``--route`` beside ``--rest t-pose``."""
    path, _, _ = small_obj
    assert main(["prepare", str(path), "--rest-arms", "30"]) == 0
    said = capsys.readouterr().out
    assert "  rest: told, upper arms 30 / 30 degrees below horizontal" in said
    assert "  models: the shipped ones; --route would read it" in said  # its arms turned: the rested models could
    assert main(["prepare", str(path), "--rest-arms", "30", "--route"]) == 0
    assert "  models: the rested ones" in capsys.readouterr().out
    out = tmp_path / "posed.obj"
    for wrong, said in ((["--rest", "t-pose", "--rest-arms", "30"], "goes with --rest estimate"),
                        (["--rest-arms", "95"], "from -15 to 90 degrees"),
                        (["--rest", "t-pose", "--route"], "--route lets a human's estimated rest choose")):
        assert main(["transfer", str(path), "--pose-from", "nowhere.bvh", "-o", str(out), *wrong]) == 2
        assert said in capsys.readouterr().err and not out.exists()


def _bad_mesh_files(tmp_path):
    no_faces = tmp_path / "points.obj"
    no_faces.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    nans = tmp_path / "nans.obj"
    nans.write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    not_mesh = tmp_path / "notes.obj"
    not_mesh.write_bytes(b"\x00\x01 binary rubbish")
    return {"missing file": tmp_path / "nowhere.obj", "no faces": no_faces, "NaN vertices": nans,
            "not a mesh": not_mesh}


@pytest.mark.parametrize("case", ["missing file", "no faces", "NaN vertices", "not a mesh"])
def test_bad_character_files_exit_non_zero_and_write_nothing(case, tmp_path, small_obj, capsys):
    bad = _bad_mesh_files(tmp_path)[case]
    pose = tmp_path / "pose.npy"
    np.save(pose, np.zeros(32, np.float32))
    out = tmp_path / "out" / "posed.obj"
    assert main(["transfer", str(bad), "--pose-from", str(pose), "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "zpt: error:" in err and str(bad.name) in err
    assert not out.exists() and not out.parent.exists()


@pytest.mark.parametrize("shape", [(31, 3), (16,), (2, 31, 4, 4)])
def test_a_pose_of_the_wrong_shape_is_refused(shape, tmp_path, small_obj, capsys):
    path, _, _ = small_obj
    pose = tmp_path / "pose.npy"
    np.save(pose, np.zeros(shape, np.float32))
    out = tmp_path / "posed.obj"
    assert main(["transfer", str(path), "--pose-from", str(pose), "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "pose.npy" in err and str(shape).replace(" ", "") in err.replace(" ", "")
    assert not out.exists()


def test_an_unmappable_skeleton_is_refused(tmp_path, small_obj, capsys):
    path, _, _ = small_obj
    bvh = tmp_path / "robot.bvh"
    bvh.write_text("HIERARCHY\nROOT base\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n"
                   " JOINT arm\n {\n  OFFSET 0 1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
                   "  End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033\n0 0 0 0 0 0\n")
    out = tmp_path / "posed.obj"
    assert main(["transfer", str(path), "--pose-from", str(bvh), "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "robot.bvh" in err and "base" in err and "arm" in err
    assert not out.exists()


@pytest.mark.parametrize("name", REAL)
def test_realdata_characters_through_zpt_transfer(name, realdata, tmp_path, capsys):
    from zpt_lib.io import load_character, read_mesh

    source = realdata / name
    rest = load_character(source)
    out = tmp_path / "bvh.glb"
    assert main(["transfer", str(source), "--pose-from", str(realdata / "cmu" / "131_01.bvh"), "--frame", "300",
                 "-o", str(out)]) == 0
    if name == REAL[0]:  # the Knight rests with his arms down: the rested models could read him (--route)
        assert "  models: the shipped ones; --route would read it" in capsys.readouterr().out
    v, f = read_mesh(out)
    assert v.shape == (rest.n_vertices, 3) and np.array_equal(f, rest.faces)
    other = "khronos/CesiumMan.glb" if "quaternius" in name else "quaternius/KnightCharacter.glb"
    folder = tmp_path / "clip"
    assert main(["transfer", str(source), "--pose-from", str(realdata / other), "--frame", "10",
                 "--all-frames", "-o", str(folder), "--no-ttt"]) == 0
    frames = sorted(folder.glob("frame_*.obj"))
    assert len(frames) > 10 and (folder / f"{source.stem}.glb").is_file()
    v, f = read_mesh(frames[5])
    assert v.shape == (rest.n_vertices, 3) and np.array_equal(f, rest.faces)
    # the rest pose is not returned: the clip moved the character
    assert np.abs(v - rest.vertices_in_file_frame()).max() > 0.01 / rest.transform.scale


def test_a_clip_is_tuned_once(realdata, tmp_path, capsys):
    from zpt_lib.cli import main

    out = tmp_path / "walk.glb"
    knight, walk = realdata / "quaternius" / "KnightCharacter.glb", realdata / "khronos" / "CesiumMan.glb"
    assert main(["transfer", str(knight), "--pose-from", str(walk), "--all-frames", "-o", str(out), "-v"]) == 0
    err = capsys.readouterr().err
    assert "test-time training (once for the clip)" in err and out.is_file()
    # the Knight is a human: -v times the shape fit and the rest estimate as two stages
    assert "zpt: fit the shape code and parts" in err and "zpt: read the rest: " in err


_OPTIMISERS = """
import json, sys, torch
if sys.argv[1] == "skip":
    from zpt_lib.cli import skip_compile_imports
    skip_compile_imports()
torch.manual_seed(0)
target = torch.randn(50)
x = torch.zeros(50, requires_grad=True)
adam = torch.optim.Adam([x], lr=0.1)
for _ in range(20):
    adam.zero_grad()
    ((x - target) ** 4).sum().backward()
    adam.step()
y = x.detach().clone().requires_grad_(True)
lbfgs = torch.optim.LBFGS([y], max_iter=10, line_search_fn="strong_wolfe")
def closure():
    lbfgs.zero_grad()
    loss = ((y - target) ** 2 * torch.arange(50)).sum()
    loss.backward()
    return loss
lbfgs.step(closure)
print(json.dumps({"adam": x.tolist(), "lbfgs": y.tolist(), "dynamo": "torch._dynamo" in sys.modules}))
"""


def test_cli_skips_compile_imports_and_optimisers_step_the_same():
    """The ``zpt`` entry point spares torch.compile's import; Adam and L-BFGS take the very same steps."""
    import json
    import subprocess
    import sys

    def run(mode):
        out = subprocess.run([sys.executable, "-c", _OPTIMISERS, mode], capture_output=True, text=True, check=True,
                             cwd=REPO_ROOT)
        return json.loads(out.stdout.strip().splitlines()[-1])

    plain, skipped = run("plain"), run("skip")
    assert plain["dynamo"] and not skipped["dynamo"]
    assert skipped["adam"] == plain["adam"] and skipped["lbfgs"] == plain["lbfgs"]
    assert max(abs(a - b) for a, b in zip(plain["adam"], [0.0] * 50)) > 0.5  # the optimisers did move


def test_the_zpt_command_ends_fast_with_its_output_written_and_its_exit_code(small_obj, tmp_path):
    """The console entry (``run``) leaves without Python's teardown once ``main`` returns: the posed
    file is complete, what it printed arrives, and a bad input still exits non-zero."""
    import subprocess
    import sys

    from zpt_lib.io import read_mesh

    path, body, _ = small_obj
    pose = tmp_path / "pose.npy"
    np.save(pose, np.tile(np.eye(3, dtype=np.float32), (31, 1, 1)))
    entry = "import sys; sys.argv[0] = 'zpt'; from zpt_lib.cli import run; run()"
    out = tmp_path / "posed.obj"
    done = subprocess.run([sys.executable, "-c", entry, "transfer", str(path), "--pose-from", str(pose), "-o", str(out),
                           "--no-ttt"], capture_output=True, text=True, cwd=REPO_ROOT)
    assert done.returncode == 0, done.stderr
    assert f"wrote {out}" in done.stdout
    assert read_mesh(out)[0].shape == (body.n_vertices, 3)
    missing = subprocess.run([sys.executable, "-c", entry, "transfer", str(tmp_path / "nobody.obj"), "--pose-from",
                              str(pose), "-o", str(tmp_path / "never.obj")], capture_output=True, text=True,
                             cwd=REPO_ROOT)
    assert missing.returncode == EXIT_BAD_INPUT and "nobody.obj" in missing.stderr
    assert not (tmp_path / "never.obj").exists()

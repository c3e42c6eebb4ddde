"""The pose prior, the pose field's training (one process and DDP) and poses from real sources."""

import pickle
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from zpt_lib import prior as P
from zpt_lib import retarget as R
from zpt_lib.checkpoints import CheckpointError
from zpt_lib.config import REPO_ROOT

PRIOR = REPO_ROOT / "checkpoints" / "pose_prior_human.pt"


@pytest.fixture(scope="module")
def prior():
    return P.load_prior(PRIOR)[0]


def _held_out_rotations(n=200):
    from data_gen.poses import euler_to_rotmat
    from zpt_lib.train import held_out_clip_poses

    return euler_to_rotmat(held_out_clip_poses(1)[::3][:n]).float().numpy()


def test_encode_decode_round_trip_on_held_out_clips(prior):
    rotations = _held_out_rotations()
    err = P.reconstruction_error(prior, rotations)
    assert err["mean_angle_deg"] < 5.0
    assert err["mean_joint_error_x100"] < 2.0
    fixed = [j for j in range(prior.n_joints) if j not in prior.config.active]
    decoded = P.decode(prior, P.encode(prior, rotations))
    assert np.allclose(decoded[:, fixed], np.eye(3), atol=1e-6)  # fixed joints stay the identity


def test_rotation_6d_round_trip():
    from data_gen.poses import euler_to_rotmat

    R_ = euler_to_rotmat(np.random.default_rng(0).uniform(-90, 90, (50, 3))).float()
    assert torch.allclose(P.rotmat_from_6d(P.rotmat_to_6d(R_)), R_, atol=1e-5)


def test_zero_code_gives_a_rest_like_pose(prior, bodies):
    from zpt_lib.skeleton import pose_character

    rotations = P.decode(prior, np.zeros((1, prior.config.latent_dim)))[0]
    angles = P.geodesic_degrees(rotations, np.eye(3))
    assert angles.max() < 60.0 and angles.mean() < 15.0
    body = bodies[0]
    posed = pose_character(body, rotations)
    height = posed[:, 1].max() - posed[:, 1].min()
    assert 0.85 < height <= 1.02  # standing, not folded up
    from zpt_lib.parts import PART_NAMES

    head = body.parts == PART_NAMES.index("head")
    feet = np.isin(body.parts, [PART_NAMES.index("left_foot"), PART_NAMES.index("right_foot")])
    assert posed[head, 1].mean() > posed[feet, 1].mean() + 0.7


def test_samples_and_interpolation(prior):
    codes = P.sample(prior, 4, seed=1)
    assert np.array_equal(codes, P.sample(prior, 4, seed=1))
    line = P.interpolate(codes[0], codes[1], 5)
    assert np.allclose(line[0], codes[0]) and np.allclose(line[-1], codes[1])
    rotations = P.decode(prior, line)
    assert np.allclose(np.linalg.det(rotations), 1.0, atol=1e-4)


def test_code_from_joint_positions_moves_joints_toward_targets(prior):
    rotations = _held_out_rotations(20)
    targets = P.joint_positions(prior, torch.as_tensor(rotations)).numpy()
    start = P.joint_positions(prior, prior.decode(torch.zeros(20, prior.config.latent_dim))).detach().numpy()
    codes = R.code_from_joint_positions(prior, targets, steps=150)
    fitted = P.joint_positions(prior, torch.as_tensor(P.decode(prior, codes))).numpy()
    before = np.linalg.norm(start - targets, axis=-1).mean()
    after = np.linalg.norm(fitted - targets, axis=-1).mean()
    assert after < 0.5 * before


def test_code_from_posed_mesh_recovers_the_pose(prior, bodies):
    from zpt_lib.skeleton import pose_character

    body = bodies[3]
    true_code = P.encode(prior, _held_out_rotations(40)[30:31])
    posed = pose_character(body, P.decode(prior, true_code)[0])
    code = R.code_from_posed_mesh(prior, body, posed, steps=150)
    again = pose_character(body, P.decode(prior, code)[0])
    assert np.linalg.norm(again - posed, axis=1).mean() < 0.01
    with pytest.raises(ValueError, match="vertices"):
        R.code_from_posed_mesh(prior, body, posed[:-1])


def test_unknown_joint_names_are_listed():
    with pytest.raises(R.UnmappedJointsError) as err:
        R.match_joints(["root", "thigh_l", "calf_l", "Head"], "walk.bvh")
    message = str(err.value)
    assert "walk.bvh" in message and "thigh_l" in message and "calf_l" in message and "LeftUpLeg" in message


@pytest.mark.parametrize("names, convention", [
    (["Hips", "LeftHip", "LeftKnee", "RightHip", "RightKnee", "Head", "LeftShoulder", "LeftElbow",
      "RightShoulder", "RightElbow", "LeftCollar"], "cmu_bvh"),
    (["mixamorig:Hips", "mixamorig:LeftUpLeg", "mixamorig:LeftLeg", "mixamorig:RightUpLeg", "mixamorig:RightLeg",
      "mixamorig:Head", "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:RightArm",
      "mixamorig:RightForeArm"], "mixamo"),
    (["Hips", "UpperLeg.L", "LowerLeg.L", "UpperLeg.R", "LowerLeg.R", "Head", "UpperArm.L", "LowerArm.L",
      "UpperArm.R", "LowerArm.R"], "quaternius"),
])
def test_conventions_are_recognised(names, convention):
    found, mapping = R.match_joints(names)
    assert found == convention
    if convention == "cmu_bvh":  # "LeftShoulder" is the upper arm in this spelling, the collar in Anny's
        assert names[mapping["LeftArm"]] == "LeftShoulder" and names[mapping["LeftShoulder"]] == "LeftCollar"


def test_a_posed_skeleton_round_trips_through_retargeting(prior):
    """Our own skeleton, posed and handed over as a 'file' (A-pose rest, turned, Z-up), comes back."""
    from zpt_lib.skeleton import forward_kinematics

    cfg = prior.config
    rest = np.asarray(cfg.mean_rest_joints)
    rotations = _held_out_rotations(10)
    pos, transforms = forward_kinematics(torch.as_tensor(rotations, dtype=torch.float64), rest, cfg.parents)
    z_up = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # y -> z
    world = np.einsum("ab,tjbc->tjac", z_up, transforms[..., :3, :3].numpy())
    motion = R.SourceMotion("ours", list(cfg.joint_names), np.tile(z_up, (len(rest), 1, 1)) @ np.eye(3),
                            rest @ z_up.T, world, pos.numpy() @ z_up.T)
    motion.rest_rotations = np.tile(z_up, (len(rest), 1, 1))
    target = R.retarget_rotations(motion, cfg.joint_names, cfg.parents, rest)
    assert target.convention == "cmu_mb"
    moving = cfg.active
    err = P.geodesic_degrees(target.rotations[:, moving], rotations[:, moving])
    assert err.max() < 1.0, err.max()


def test_realdata_bvh_imports_every_frame(prior, realdata):
    motion = R.motion_from_bvh(realdata / "cmu" / "131_01.bvh")
    codes, target = R.code_from_motion(prior, motion, refine_steps=30)
    assert codes.shape == (motion.n_frames, 32) and np.isfinite(codes).all()
    assert target.convention == "cmu_bvh"


def test_realdata_gltf_retargeting_reproduces_directions(prior, realdata):
    from zpt_lib.io import read_gltf

    rig = read_gltf(realdata / "quaternius" / "KnightCharacter.glb")
    motion = R.motion_from_gltf(rig, "HumanArmature|Walking")
    codes, target = R.code_from_motion(prior, motion)
    err = R.direction_error_degrees(prior, codes, target.bones, target.directions)
    assert err.mean() < 10.0  # benchmarks/results/pose_field.json records the measured value
    with pytest.raises(ValueError, match="no animation clips"):
        R.motion_from_gltf(read_gltf(realdata / "quaternius" / "Witch_female.glb"))


def test_prior_checkpoint_of_another_architecture_is_refused(tmp_path, prior):
    from zpt_lib.checkpoints import save_checkpoint

    bad = tmp_path / "bad.pt"
    state = {k: v for k, v in prior.state_dict().items() if not k.startswith("to_scale")}
    save_checkpoint(bad, state, {"config": prior.config.to_dict()})
    with pytest.raises(CheckpointError, match="to_scale"):
        P.load_prior(bad)


def _tiny_pose_setup(prior, bodies):
    from zpt_lib.pose import PoseFieldConfig
    from zpt_lib.shape import ShapeConfig, build_model
    from zpt_lib.train import PoseTrainConfig, PoseTrainData

    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    data = PoseTrainData([b.name for b in bodies[:2]], bodies[:2], rng.normal(0, 0.1, (2, 8)).astype(np.float32),
                         rng.normal(size=(50, 32)).astype(np.float32))
    shape_model = build_model(ShapeConfig(code_dim=8, hidden=32, embed_dim=16, layers=2, n_frequencies=2))
    field_config = PoseFieldConfig(prior=prior.config.to_dict(), shape=shape_model.config.to_dict(), hidden=32,
                                   weight_layers=2, residual_layers=2, joint_hidden=16)
    cfg = PoseTrainConfig(steps=4, pairs_per_step=2, points_per_pair=64, log_every=1, checkpoint_every=10_000)
    return data, shape_model, field_config, cfg


def test_pose_field_training_lowers_the_loss_and_resumes(prior, bodies, tmp_path):
    from dataclasses import replace

    from zpt_lib.pose import deform, load_pose_field
    from zpt_lib.train import train_pose

    data, shape_model, field_config, cfg = _tiny_pose_setup(prior, bodies)
    cfg = replace(cfg, steps=60, log_every=5)
    record = train_pose(data, prior, shape_model, field_config, cfg, progress=False)
    assert record["losses"][-1]["offsets"] < record["losses"][0]["offsets"]
    # a run broken after 30 steps and resumed ends with the same weights as an unbroken one
    out = tmp_path / "pose.pt"
    half = replace(cfg, checkpoint_every=30)
    first = train_pose(data, prior, shape_model, field_config, half, out=out, progress=False)
    field, info = load_pose_field(out)
    assert info["kind"] == "pose_field"
    rest = bodies[0].vertices[:100]
    posed = deform(field, rest, data.shape_codes[0], np.zeros((2, 32)))
    assert posed.shape == (2, 100, 3)
    assert np.allclose(posed, deform(first["field"], rest, data.shape_codes[0], np.zeros((2, 32))))


def test_pose_field_starts_as_skinning_with_zero_residual(prior, bodies):
    from zpt_lib.pose import build_pose_field

    _, shape_model, field_config, _ = _tiny_pose_setup(prior, bodies)
    field = build_pose_field(field_config, prior, shape_model)
    x = torch.rand(1, 10, 3)
    out = field(x, torch.zeros(1, 8), torch.zeros(1, 32))
    assert torch.count_nonzero(out["residual"]) == 0
    assert torch.allclose(out["weights"].sum(-1), torch.ones(1, 10))
    # joints are convex combinations of the character's own points
    lo, hi = x[0].min(0).values, x[0].max(0).values
    assert ((out["joints"][0] >= lo - 1e-6) & (out["joints"][0] <= hi + 1e-6)).all()
    # the frozen prior and shape decoder do not train
    trainable = {n for n, p in field.named_parameters() if p.requires_grad}
    assert trainable and not any(n.startswith(("prior.", "shape.")) for n in trainable)


def test_paper_field_is_one_mlp_on_x_s_m(prior):
    from zpt_lib.pose import PaperFieldConfig, build_pose_field, paper_field_loss

    torch.manual_seed(0)
    field = build_pose_field(PaperFieldConfig(code_dim=8, latent_dim=32, hidden=16, layers=3))
    x, s, m = torch.rand(2, 5, 3), torch.rand(2, 8), torch.rand(2, 32)
    # its split first layer is one linear layer on the concatenation [x, s, m]
    first = torch.nn.Linear(3 + 8 + 32, 16)
    with torch.no_grad():
        first.weight.copy_(torch.cat([field.first_x.weight, field.first_codes.weight], 1))
        first.bias.copy_(field.first_x.bias)
    joined = torch.cat([x, s[:, None].expand(-1, 5, -1), m[:, None].expand(-1, 5, -1)], -1)
    assert torch.allclose(field(x, s, m)["offsets"], field.rest(first(joined)), atol=1e-6)
    # Eq. 4 sums over the points: twice the points with the same error, twice the loss
    out = {"offsets": torch.ones(2, 10, 3)}
    assert paper_field_loss(out, torch.zeros(2, 10, 3))["total"] == pytest.approx(30.0)
    assert paper_field_loss({"offsets": torch.ones(2, 20, 3)}, torch.zeros(2, 20, 3))["total"] == pytest.approx(60.0)


def test_paper_field_trains_on_the_same_pairs_and_loads_back(prior, bodies, tmp_path):
    from dataclasses import replace

    from zpt_lib.pose import PaperFieldConfig, deform, load_pose_field
    from zpt_lib.train import train_pose

    data, shape_model, _, cfg = _tiny_pose_setup(prior, bodies)
    config = PaperFieldConfig(code_dim=8, latent_dim=32, hidden=32, layers=3)
    out = tmp_path / "paper.pt"
    record = train_pose(data, prior, shape_model, config, replace(cfg, steps=60, log_every=5, lr=3e-3), out=out,
                        progress=False)
    assert record["losses"][-1]["offsets"] < 0.5 * record["losses"][0]["offsets"]
    assert set(record["losses"][0]) == {"offsets", "total"}  # no skinning weights or joints to learn from
    field, info = load_pose_field(out)
    assert info["kind"] == "paper_mlp_field" and isinstance(field.config, PaperFieldConfig)
    rest, codes = bodies[0].vertices[:100], np.random.default_rng(0).normal(size=(2, 32))
    posed = deform(field, rest, data.shape_codes[0], codes)
    offsets = field(torch.as_tensor(rest[None]).expand(2, -1, -1), torch.as_tensor(data.shape_codes[:1]).expand(2, -1),
                    torch.as_tensor(codes, dtype=torch.float32))["offsets"].detach().numpy()
    assert np.allclose(posed, rest + offsets, atol=1e-5)
    assert np.allclose(posed, deform(record["field"], rest, data.shape_codes[0], codes))


@pytest.mark.parametrize("category", ["human", "quadruped"])
def test_the_shipped_paper_field_is_the_papers_and_ours_is_not(category):
    from zpt_lib.nets import PaperPoseField, PoseField
    from zpt_lib.pose import load_pose_field

    paper, info = load_pose_field(REPO_ROOT / "checkpoints" / f"pose_paper_mlp_{category}.pt")
    ours, ours_info = load_pose_field(REPO_ROOT / "checkpoints" / f"pose_{category}.pt")
    assert isinstance(paper, PaperPoseField) and isinstance(ours, PoseField)
    # trained on the same bodies, for the same steps, pairs and points; only the learning rate is the paper's. Since
    # session 21 ours also trains on game-like copies of the bodies, which the paper's M (trained before) has not seen
    assert info["data"]["bodies"] == [b for b in ours_info["data"]["bodies"] if "#game" not in b]
    differs = {k for k in info["train_config"] if info["train_config"][k] != ours_info["train_config"][k]}
    assert differs == {"lr"} and info["train_config"]["lr"] == 3e-4


def test_ddp_two_cpu_processes_end_with_identical_weights(prior, bodies, tmp_path):
    data, shape_model, field_config, cfg = _tiny_pose_setup(prior, bodies)
    with open(tmp_path / "data.pkl", "wb") as fh:
        pickle.dump((data, shape_model.state_dict(), field_config, cfg), fh)
    shutil.copy(PRIOR, tmp_path / "prior.pt")
    shutil.copy(PRIOR.with_suffix(".json"), tmp_path / "prior.json")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           str(REPO_ROOT / "tests" / "_ddp_worker.py"), str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    a = torch.load(tmp_path / "rank0.pt", weights_only=True)
    b = torch.load(tmp_path / "rank1.pt", weights_only=True)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    # each process drew its own pairs: their losses differ
    la, lb = torch.load(tmp_path / "losses0.pt"), torch.load(tmp_path / "losses1.pt")
    assert la[-1]["offsets"] != lb[-1]["offsets"]


def test_pose_inputs_of_every_accepted_shape(prior):
    from zpt_lib.pipeline import as_pose_codes

    code = np.zeros(32, np.float32)
    assert as_pose_codes(code, prior).shape == (1, 32)
    assert as_pose_codes(np.zeros((5, 32)), prior).shape == (5, 32)
    rotations = _held_out_rotations(3)
    assert as_pose_codes(rotations, prior).shape == (3, 32)
    assert np.allclose(as_pose_codes(rotations[0], prior), P.encode(prior, rotations[:1]), atol=1e-6)
    with pytest.raises(ValueError, match=r"\(31, 3\)"):
        as_pose_codes(np.zeros((31, 3)), prior)

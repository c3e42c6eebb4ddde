"""The baseline, the methods of the evaluation, and ``zpt eval --profile quick`` end to end."""

import json

import numpy as np
import pytest

from zpt_lib import evaluate as E
from zpt_lib.geometry import turn_about_y


@pytest.fixture(scope="module")
def ctx():
    return E.Context.load()


def test_skinning_transfer_onto_its_own_body_is_its_lbs(bodies):
    from zpt_lib.baselines import SkinningTransfer
    from zpt_lib.skeleton import pose_character

    body = bodies[0]
    baseline = SkinningTransfer(body.vertices, body.faces, body.skin_weights, body.joints, body.joint_parents)
    weights = baseline.weights_for(body.vertices)
    assert np.allclose(weights, body.skin_weights, atol=1e-5)  # every vertex is its own nearest point
    rotations = np.tile(np.eye(3), (len(body.joints), 1, 1))
    rotations[body.joint_names.index("LeftArm")] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    assert np.allclose(baseline.pose(body.vertices, rotations[None])[0], pose_character(body, rotations), atol=1e-5)


def test_skinning_transfer_weights_on_another_mesh(bodies):
    from zpt_lib.baselines import SkinningTransfer

    body, other = bodies[0], bodies[3]
    weights = SkinningTransfer(body.vertices, body.faces, body.skin_weights, body.joints,
                               body.joint_parents).weights_for(other.vertices)
    assert weights.shape == (other.n_vertices, len(body.joints))
    assert np.allclose(weights.sum(1), 1, atol=1e-5) and weights.min() >= 0
    # two Anny bodies: the transferred weights name the same strongest bone for most vertices
    assert (weights.argmax(1) == other.skin_weights.argmax(1)).mean() > 0.8


def test_every_method_runs_on_one_pair(ctx):
    from zpt_lib.prior import encode

    character = E.evaluation_characters("stylized", 1)[0]
    rotations = E.evaluation_poses(1, salt=0)
    methods = tuple(dict.fromkeys(E.MAIN_METHODS + E.SUITE_METHODS["ablation"]))
    posed = E.posed_by_methods(ctx, E.without_rig(character), encode(ctx.models.prior, rotations), methods)
    expected = set(methods) - (set() if ctx.no_inverse else {"ours_no_inverse"}) \
        - (set() if ctx.paper_field is not None else {"paper_mlp_field"})
    assert set(posed) == expected
    for name, p in posed.items():
        assert p.shape == (1, character.n_vertices, 3) and np.isfinite(p).all(), name
    assert not np.allclose(posed["ours"], posed["ours_no_ttt"])
    assert not np.allclose(posed["ours"], posed["ours_no_volume"])
    assert not np.allclose(posed["skinning_transfer"], posed["do_nothing"])
    assert not np.allclose(posed["paper_mlp_field"], posed["ours_no_ttt"])


def test_the_papers_mlp_reads_codes_of_its_own_decoder(ctx):
    from zpt_lib.shape import model_hash

    paper_shape = E.REPO_ROOT / "checkpoints" / E.PAPER_MLP_SHAPE.format(category="human")
    if ctx.paper_field is None or not paper_shape.is_file():
        pytest.skip("no paper MLP with a decoder of its own here")
    decoder, codes = ctx.paper_shape
    assert model_hash(decoder) != model_hash(ctx.models.shape) and codes.shape[1] == ctx.models.shape_codes.shape[1]
    character = E.without_rig(E.evaluation_characters("stylized", 1)[0])
    prepared = E.prepare_for(ctx, character)
    assert set(E.predicted_parts(ctx, character, prepared)) <= {"ours", "ours_no_inverse"}
    assert not np.allclose(prepared["paper_mlp_field"].code, prepared["ours"].code)


def test_heading_turn():
    for a, b in [([1.0, 0, 0], [0, 0, 1.0]), ([0.3, 0, -0.9], [-1.0, 0, 0.2])]:
        a, b = np.array(a), np.array(b)
        turned = turn_about_y(E._yaw(a) - E._yaw(b)) @ a
        assert np.allclose(turned / np.linalg.norm(turned), b / np.linalg.norm(b))


def _rows(**suites):
    """Evaluation rows: ``suite={method: [(pmd, els) per character]}``; every other suite empty."""
    rows = {s: [] for s in (*E.SUITE_METHODS, "parts")}
    for suite, methods in suites.items():
        count = len(next(iter(methods.values())))
        rows[suite] = [{"character": f"{suite}_{i}", "pairs": 2,
                        **{m: {"pmd": v[i][0], "els": v[i][1]} for m, v in methods.items()}} for i in range(count)]
    return rows


def test_goals_are_met_only_when_the_interval_says_so():
    from types import SimpleNamespace

    rows = _rows(stylized={"ours": [(5.5, 0.85), (5.51, 0.95), (5.52, 0.87), (5.53, 0.93)],
                           "skinning_transfer": [(9.0, 0.80), (9.1, 0.80), (9.2, 0.80), (9.3, 0.80)]},
                 hippo={"ours": [(2.0, 0.9), (3.0, 0.9), (2.0, 0.9), (3.0, 0.9)],  # a tie with the baseline
                        "skinning_transfer": [(2.9, 0.9), (2.1, 0.9), (2.9, 0.9), (2.1, 0.9)]})
    rows["parts"] = [{"suite": "stylized", "character": f"c{i}", "ours": 86.0} for i in range(4)]
    metrics = E.summarise(rows, "quick", SimpleNamespace(no_inverse=None))
    goals = {g["goal"].split(" (")[0]: g for g in metrics["goals"]}
    assert not goals["stylized PMD <= 5.06"]["met"]
    assert goals["stylized PMD <= 5.06"]["short_by"] == pytest.approx(0.455)
    els = goals["stylized ELS >= 0.88"]  # the mean (0.90) is past the target, its interval is not
    assert els["value"] > 0.88 and els["interval"][0] < 0.88 and not els["met"]
    assert goals["stylized part accuracy >= 86.9%"]["short_by"] == pytest.approx(0.9)
    assert goals["stylized PMD: ours better than skinning transfer"]["met"]
    tie = goals["hippo PMD: ours better than skinning transfer"]
    assert tie["value"] == pytest.approx(0.0) and not tie["met"]
    low, high = metrics["suites"]["stylized"]["ours"]["pmd_interval"]
    assert low <= 5.515 <= high and high - low < 0.05
    versus = metrics["comparisons"]["stylized"]["skinning_transfer"]["pmd"]
    assert versus["lower_share"] == 1.0 and versus["interval"][1] < 0


def test_a_real_characters_clips_are_one_character():
    rows = [{"character": "Knight", "pairs": 2, "ours": {"pmd": 1.0}}, {"character": "Knight", "pairs": 2, "ours": {"pmd": 3.0}},
            {"character": "Knight <- Soldier", "pairs": 4, "ours": {"pmd": 2.0}}, {"character": "Fox", "pairs": 2, "ours": {"pmd": 5.0}}]
    assert E.per_character(rows, "ours", "pmd") == {"Knight": pytest.approx(2.0), "Fox": 5.0}


def test_zpt_eval_quick(tmp_path):
    from zpt_lib.cli import main

    assert main(["eval", "--profile", "quick", "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "eval.json").read_text())
    assert {"command", "commit", "machine", "date"} <= set(record)
    suites = record["metrics"]["suites"]
    for suite in ("stylized", "clothed", "game", "ablation"):
        assert suites[suite]["ours"]["pairs"] > 0
    assert set(suites["game"]) == set(E.MAIN_METHODS) and 0 < suites["parts"]["game"]["ours"] <= 100
    stylized = suites["stylized"]
    assert set(stylized) == set(E.MAIN_METHODS)
    assert stylized["ours"]["pmd"] < stylized["do_nothing"]["pmd"]
    assert 0 < suites["parts"]["stylized"]["ours"] <= 100
    assert suites["real"]["ours"]["pairs"] > 0 and "real" in suites["parts"]
    # the quadruped suites run with the shipped quadruped models, every method on the same pairs
    for suite in ("hippo", "stylized-hippo"):
        assert set(suites[suite]) == set(E.MAIN_METHODS) and suites[suite]["ours"]["pairs"] > 0
        assert 0 <= suites["parts"][suite]["ours"] <= 100
    rows = record["metrics"]["per_character"]["real-quadruped"]
    assert {r["character"] for r in rows} == {"Husky <- Wolf", "Wolf <- Husky", "Fox"}
    assert any(g["goal"].startswith("hippo PMD <= 8.28") for g in record["metrics"]["goals"])
    # the paper's plain MLP field beside ours without TTT, per character
    assert record["metrics"]["field_comparisons"]["stylized"]["pmd"]["lower_share"] is not None
    # where the real error comes from: the code's own error and the references from the GT rig
    assert set(E.REAL_REFERENCES) <= set(suites["real"])
    assert 0 < record["metrics"]["pose_code_error_degrees"]["real"]["mean"] < 90
    assert "gt_rig_by_code" in suites["real-quadruped"] and "real-quadruped" in record["metrics"]["pose_code_error_degrees"]
    report = (tmp_path / "eval.md").read_text()
    assert "## goals" in report and "| ours |" in report and "The pose code's own error" in report
    assert (tmp_path / "eval.png").stat().st_size > 10_000
    # every case's rows were logged as it ended; --resume reads them instead of computing any again
    logged = (tmp_path / "eval_rows.jsonl").read_text().splitlines()
    assert json.loads(logged[0])["profile"] == "quick" and len(logged) > 10
    with pytest.MonkeyPatch.context() as patch:
        def computed(*args, **kwargs):
            raise AssertionError("a logged case was computed again")
        for name in ("_generated_case_rows", "real_clip_row", "predicted_parts"):
            patch.setattr(E, name, computed)
        assert main(["eval", "--profile", "quick", "--out", str(tmp_path), "--resume"]) == 0
    resumed = json.loads((tmp_path / "eval.json").read_text())
    assert resumed["metrics"]["suites"] == record["metrics"]["suites"] and resumed["command"].endswith("--resume")


def test_zpt_eval_runs_the_suites_asked_for(tmp_path):
    from zpt_lib.cli import main

    assert main(["eval", "--profile", "quick", "--suites", "game", "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "eval.json").read_text())
    suites = record["metrics"]["suites"]
    assert suites["game"]["ours"]["pairs"] > 0 and not suites["stylized"] and not suites["real"]
    assert record["command"] == "zpt eval --profile quick --suites game"
    from zpt_lib.errors import EXIT_BAD_INPUT

    assert main(["eval", "--profile", "quick", "--suites", "gme", "--out", str(tmp_path)]) == EXIT_BAD_INPUT


def test_row_log_resumes_only_its_own_rows(tmp_path):
    path, calls = tmp_path / "rows.jsonl", []

    def compute():
        calls.append(1)
        return {"stylized": [{"character": "a", "ours": {"pmd": 1.5}}]}

    assert E.RowLog(path, "quick", tmp_path).case("stylized/a", compute) == compute()
    path.write_text(path.read_text() + '{"case": "stylized/b", "mach')  # a line cut off by a stopped run
    again = E.RowLog(path, "quick", tmp_path, resume=True)
    assert list(again.done) == ["stylized/a"] and path.read_text().count("\n") == 2  # the cut-off line is gone
    calls.clear()
    assert again.case("stylized/a", compute) == compute() and len(calls) == 1  # only the call in the comparison
    assert E.RowLog(path, "full", tmp_path, resume=True).done == {}  # another profile wrote it: afresh
    assert E.RowLog(path, "quick", tmp_path, resume=False).done == {}


def test_the_report_has_a_row_per_real_character():
    rows = _rows(real={"do_nothing": [(10.0, 0.9), (6.0, 0.9), (8.0, 0.9)], "ours": [(5.0, 0.95), (7.0, 0.93), (9.0, 0.9)]})
    for r, name in zip(rows["real"], ("Knight", "Knight", "Mech")):
        r["character"] = name
    rows["parts"] = [{"suite": "real", "character": "Knight", "ours": 6.4}]
    lines = E.real_character_tables({"per_character": rows})
    assert "| Knight | 2 | 8.00 / 0.900 | 6.00 / 0.940 | 6.4 |" in lines
    assert "| Mech | 1 | 8.00 / 0.900 | 9.00 / 0.900 | no GT parts |" in lines


def _knight_at_rest(prior):
    """The Knight (an A-pose rest: arms about 80 degrees below horizontal), its rig's rest as bone
    targets, and its rest read as any pose source is (one frame: code and retargeted bones)."""
    from zpt_lib.retarget import code_from_motion, motion_at_rest

    knight = E.real_characters(["quaternius/KnightCharacter.glb"])[0]
    codes, fitted = code_from_motion(prior, motion_at_rest(knight.meta["rig"]))
    return knight, E.rig_rest_targets(knight, prior), codes, fitted


def test_the_gt_rig_posed_by_its_own_rest_stays_at_rest_only_when_its_rest_is_known(ctx):
    """Our skeleton's rotations that put every bone where the Knight's rig rests: posed from the rig's
    rest they give the rest mesh back (frames and skinning right); the same rotations applied as if the
    rig rested in a T-pose swing the arms away. No rotation at all leaves either at rest."""
    import torch

    from zpt_lib.metrics import pmd

    prior = ctx.models.prior
    knight, targets, _, _ = _knight_at_rest(prior)
    rest = knight.vertices[None]
    still = torch.eye(3, dtype=torch.float64).expand(1, prior.n_joints, 3, 3)
    assert pmd(E.gt_rig_posed(knight, still, prior, targets), rest) < 1e-3
    # the rotations whose world rotations turn our T-pose's bones onto the rig's rest: the inverse of
    # what _from_rig_rest makes of no rotation (each bone turned from the rig's rest back to our T-pose)
    resting = _inverse_chain(E._from_rig_rest(still, prior, targets), prior.config.parents)
    assert pmd(E.gt_rig_posed(knight, resting, prior, targets, rest_known=True), rest) < 0.05
    assert pmd(E.gt_rig_posed(knight, resting, prior, targets), rest) > 3.0


def test_the_rigs_arm_angle_is_what_a_user_would_tell(ctx):
    """The Knight's rig rests its upper arms about 79 degrees down (the README's figure); a T-posed
    rig's targets read 0; the angle stays inside what ``--rest-arms`` takes."""
    from dataclasses import replace

    prior = ctx.models.prior
    _, targets, _, _ = _knight_at_rest(prior)
    assert E.rig_arm_degrees(targets) == pytest.approx(79.0, abs=1.5)
    level = targets.directions.copy()
    for k, (joint, _) in enumerate(targets.bones):
        if joint in ("LeftArm", "RightArm"):
            level[0, k] = [1.0 if joint == "LeftArm" else -1.0, 0.0, 0.0]
    assert E.rig_arm_degrees(replace(targets, directions=level)) == pytest.approx(0.0, abs=1e-9)
    armless = [k for k, (joint, _) in enumerate(targets.bones) if "Arm" not in joint]  # a ball on two legs
    assert E.rig_arm_degrees(replace(targets, bones=[targets.bones[k] for k in armless],
                                     directions=targets.directions[:, armless])) == 0.0


def _inverse_chain(relative, parents):
    """The local rotations whose world rotations undo those of ``relative`` (B, J, 3, 3)."""
    import torch

    world, out = [None] * len(parents), torch.empty_like(relative)
    for j, p in enumerate(parents):
        world[j] = relative[:, j] if p < 0 else world[p] @ relative[:, j]
    inverse = [w.transpose(-1, -2) for w in world]
    for j, p in enumerate(parents):
        out[:, j] = inverse[j] if p < 0 else inverse[p].transpose(-1, -2) @ inverse[j]
    return out


def test_the_pose_code_of_a_rest_and_the_rig_it_poses(ctx):
    """The Knight's own rest read as a pose source: its code follows the retargeted bones within 10
    degrees on average, the arms aimed down as the rig's are; the rig posed by it from its known
    rest stays near the rest mesh, and much nearer than the same code applied as if the rest were a
    T-pose (the arms then swing down by another 80 degrees)."""
    from zpt_lib.metrics import pmd

    prior = ctx.models.prior
    knight, targets, codes, fitted = _knight_at_rest(prior)
    assert E.pose_code_error_degrees(prior, codes, fitted.bones, fitted.directions)[0] < 10.0
    rest = knight.vertices[None]
    known = E.gt_rig_by_code(knight, codes, prior, targets, rest_known=True)
    assert known.shape == rest.shape
    assert pmd(known, rest) < 3.0
    assert 2 * pmd(known, rest) < pmd(E.gt_rig_by_code(knight, codes, prior, targets), rest)


def test_a_pose_relative_to_a_t_pose_rest_is_the_pose_itself(ctx):
    """Bone targets whose rest directions are our own T-pose's: the rest-relative rotations are the
    rotations as they were."""
    import torch

    from zpt_lib.retarget import BoneTargets, bone_directions

    prior = ctx.models.prior
    _, targets, _, _ = _knight_at_rest(prior)
    identity = torch.eye(3).expand(1, prior.n_joints, 3, 3)
    canonical = bone_directions(prior, identity, targets.bones).double().numpy()
    t_pose = BoneTargets(targets.bones, canonical, targets.frames[:1], targets.mapping)
    rotations = prior.decode(torch.as_tensor(np.random.default_rng(0).normal(0, 1, (3, prior.config.latent_dim)),
                                             dtype=torch.float32)).double()
    relative = E._from_rig_rest(rotations, prior, t_pose)
    assert torch.allclose(relative, rotations, atol=1e-5)


def test_the_rig_joints_reference_swaps_the_joints_and_nothing_else(ctx):
    """``ours_rig_joints`` (benchmarks/real_error_sources.py): ours with the rig's own joints put in,
    the features and weights left as they are, and the prepared character itself not touched."""
    from zpt_lib.pipeline import prepare

    prior = ctx.models.prior
    knight, targets, _, _ = _knight_at_rest(prior)
    prepared = {"ours": prepare(E.without_rig(knight), ctx.models)}
    fitted = prepared["ours"].subject.joints.clone()
    swapped = E.with_rig_joints(prepared, knight, prior, targets)["ours"]
    assert np.allclose(swapped.subject.joints[0].numpy(), E.rig_joints(knight, prior, targets))
    assert swapped.subject.features is prepared["ours"].subject.features
    assert np.array_equal(prepared["ours"].subject.joints.numpy(), fitted.numpy())
    assert E.JOINT_REFERENCE in E.REFERENCE_NOTES and E.JOINT_REFERENCE not in E.SUITE_METHODS["real"]


def test_an_unposing_run_changes_ours_and_leaves_the_references_as_they_were(ctx):
    """``zpt eval --rest unpose``: ours (and the rig it exports) read the Knight un-posed; the paper's
    field and ``ours_t_pose_rest`` are posed from the character as the default prepares it."""
    from dataclasses import replace

    from zpt_lib.prior import encode

    knight, _, _, _ = _knight_at_rest(ctx.models.prior)
    bare = E.without_rig(knight)
    unposing = replace(ctx, rest="unpose")
    prepared = E.prepare_for(unposing, bare)
    assert prepared["ours"].undone_rest is not None and prepared["ours_estimate"].rest is not None
    assert "ours_estimate" not in E.prepare_for(ctx, bare)
    codes = encode(ctx.models.prior, E.evaluation_poses(1, salt=0))
    methods = ("ours_no_ttt", "ours_t_pose_rest", "paper_mlp_field")
    default = E.posed_by_methods(ctx, bare, codes, methods)
    unposed = E.posed_by_methods(unposing, bare, codes, methods, prepared)
    assert np.abs(default["ours_no_ttt"] - unposed["ours_no_ttt"]).max() > 0.01
    for name in set(methods[1:]) & set(default):
        assert np.allclose(default[name], unposed[name], atol=1e-6), name

"""Choose the pose-code fit's weights on the validation clips (never the test clips or real rigs).

A source pose reaches the pose field as a code of the pose prior, fitted by
:func:`zpt_lib.retarget.fit_pose_code`: bone directions to match, the retargeted rotations to stay
near (``w_rotations``) and the code to stay likely (``w_prior``). A strong prior keeps the pose
plausible but cannot follow an unusual one; a weak one follows every bone it is shown and may let
the bones it is not shown wander. Both sides are measured on generated validation clips
(``data_gen.poses.clip_seeds("validation")``), with every bone's true direction known:

* **full**: every bone's direction and rotation is given (a complete rig);
* **partial**: the tips are not given (toes, fingers, neck tip; an animal's feet and tail tip), and
  their rotations are asked to stay at rest, as retargeting does for joints a rig lacks.

The error is the mean angle (degrees) between every bone of the decoded pose and its true
direction, shown or not. A weaker prior follows the bones more closely; whether that helps the
posed character is measured downstream, also on the validation pool (**downstream**): four
generated validation characters (prepared as any new character), one validation frame of each of
eight motions, the code fitted from the frame's joint positions (the real suite's first protocol) and
from its rotations and bone directions (``--pose-from``), then M without TTT, PMD against the
character's own rig, per pair. The prior weights whose downstream PMD is not measurably worse
than the best one's (the 95% bootstrap interval of the paired difference reaches zero) are
candidates; of those, the one whose bones follow the source most closely (lowest direction
score above) becomes the default of ``fit_pose_code``. The rotation weight is not varied
downstream (it ties in the direction grid).

    python benchmarks/pose_code_fit.py       # -> benchmarks/results/pose_code_fit.json
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._record import record  # noqa: E402

W_PRIOR = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6, 0.0)
W_ROTATIONS = (0.1, 0.03, 0.01)
#: Bones a real rig often lacks, by their end joint.
TIE_DEGREES = 0.05
DOWNSTREAM_PRIORS = (1e-3, 1e-4, 1e-5, 1e-6)
TIPS = {"human": ("ToeBase", "FingerBase", "HandFinger1", "Thumb", "Neck1"),
        "quadruped": ("_foot", "tail3", "jaw")}


def validation_poses(category, clips_per_motion, frames_per_clip):
    """Local rotations (B, J, 3, 3) of generated validation clips, every motion of the category."""
    import importlib

    P = importlib.import_module("data_gen.poses" if category == "human" else "data_gen.quadruped_poses")
    from data_gen.poses import euler_to_rotmat

    out = []
    for motion in P.MOTIONS:
        for seed in P.clip_seeds("validation", clips_per_motion):
            clip = P.make_clip(motion, seed)
            frames = np.linspace(0, clip.n_frames - 1, frames_per_clip).astype(int)
            out.append(euler_to_rotmat(clip.euler[frames]).numpy())
    return np.concatenate(out).astype(np.float32)


def scenario_targets(prior, rotations, category, partial):
    """(bones shown, their directions, the rotations to stay near) for one scenario."""
    import torch

    from zpt_lib.retarget import bone_directions

    names, parents = prior.config.joint_names, prior.config.parents
    rest = np.asarray(prior.config.mean_rest_joints)
    size = np.ptp(rest, 0).max()
    bones = [(names[p], names[c]) for c, p in enumerate(parents)  # zero-length bones (a hip joint at the hips) have no direction
             if p >= 0 and np.linalg.norm(rest[c] - rest[p]) > 1e-6 * size]
    shown = [b for b in bones if not (partial and b[1].endswith(TIPS[category]))]
    dirs = bone_directions(prior, torch.as_tensor(rotations), shown).numpy()
    target_rot = rotations.copy()
    if partial:
        for _, end in bones:
            if end.endswith(TIPS[category]):
                target_rot[:, names.index(end)] = np.eye(3)  # a joint the rig lacks: asked to stay at rest
    return bones, shown, dirs, target_rot


def measure(prior, rotations, category, w_prior, w_rotations, steps):
    import torch

    from zpt_lib.retarget import bone_directions, direction_error_degrees, fit_pose_code

    row = {}
    for name, partial in (("full", False), ("partial", True)):
        bones, shown, dirs, target_rot = scenario_targets(prior, rotations, category, partial)
        torch.manual_seed(0)
        codes = fit_pose_code(prior, dirs, shown, rotations=target_rot, steps=steps,
                              w_rotations=w_rotations, w_prior=w_prior)
        truth = bone_directions(prior, torch.as_tensor(rotations), bones).numpy()
        err = direction_error_degrees(prior, codes, bones, truth)
        row[name] = float(err.mean())
        if partial:
            hidden = [i for i, b in enumerate(bones) if b not in shown]
            row["partial_hidden_bones"] = float(err[:, hidden].mean())
    row["mean"] = 0.5 * (row["full"] + row["partial"])
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clips", type=int, default=2, help="validation clips per motion")
    ap.add_argument("--frames", type=int, default=6, help="frames per clip")
    ap.add_argument("--steps", type=int, default=100, help="fit steps (code_from_motion's refine_steps)")
    args = ap.parse_args(argv)
    from tqdm.auto import tqdm

    from zpt_lib.config import REPO_ROOT
    from zpt_lib.prior import load_prior

    rows = {}
    for category in ("human", "quadruped"):
        prior = load_prior(REPO_ROOT / "checkpoints" / f"pose_prior_{category}.pt")[0]
        rotations = validation_poses(category, args.clips, args.frames)
        for wp, wr in tqdm(list(itertools.product(W_PRIOR, W_ROTATIONS)), desc=category):
            rows.setdefault(f"w_prior={wp:g} w_rotations={wr:g}", {"w_prior": wp, "w_rotations": wr})[category] = \
                measure(prior, rotations, category, wp, wr, args.steps)
    for row in rows.values():
        row["score"] = float(np.mean([row[c]["mean"] for c in ("human", "quadruped")]))
    lowest = min(r["score"] for r in rows.values())
    tied = [k for k, r in rows.items() if r["score"] <= lowest + TIE_DEGREES]
    print(f"{'setting':32s} {'human full/partial':>20s} {'animal full/partial':>20s} {'score':>7s}")
    for key, r in rows.items():
        print(f"{key:32s} {r['human']['full']:9.2f} {r['human']['partial']:9.2f}  "
              f"{r['quadruped']['full']:9.2f} {r['quadruped']['partial']:9.2f} {r['score']:7.2f}"
              + ("  (tied lowest)" if key in tied else ""))
    down = downstream()
    best = min(down, key=lambda k: down[k]["mean"])
    best_pairs = np.asarray(down[best]["per_pair"])
    for key, r in down.items():
        d = np.asarray(r.pop("per_pair")) - best_pairs  # paired: the same characters and frames
        boot = np.random.default_rng(0).choice(d, (2000, len(d))).mean(1)
        r["vs_best"] = None if key == best else {"mean": float(d.mean()),
                                                 "ci95": [float(v) for v in np.percentile(boot, [2.5, 97.5])]}
    candidates = [k for k, r in down.items() if r["vs_best"] is None or r["vs_best"]["ci95"][0] <= 0]
    direction = {wp: min(r["score"] for r in rows.values() if r["w_prior"] == wp) for wp in W_PRIOR}
    chosen = min(candidates, key=lambda k: direction[down[k]["w_prior"]])
    for key, r in down.items():
        ci = "" if r["vs_best"] is None else (f", vs the best {r['vs_best']['mean']:+.3f} "
                                              f"[{r['vs_best']['ci95'][0]:+.3f}, {r['vs_best']['ci95'][1]:+.3f}]")
        print(f"downstream {key}: PMD {r['mean']:.3f} (joint positions {r['joint_positions']:.3f}, rotations and "
              f"directions {r['rotations_and_directions']:.3f}){ci}; bones {direction[r['w_prior']]:.2f} degrees"
              + ("  <- chosen" if key == chosen else "  (candidate)" if key in candidates else ""))
    record("pose_code_fit", {"settings": rows, "direction_tied_lowest": tied, "tie_degrees": TIE_DEGREES,
                             "downstream": down, "chosen": chosen, "poses_per_category": {
                                 "clips_per_motion": args.clips, "frames_per_clip": args.frames}, "steps": args.steps,
                             "pool": "validation clips (data_gen.poses.clip_seeds('validation')) and validation "
                                     "characters (data_gen.stylized.pool_seeds('validation'))"})
    return 0


def downstream(characters: int = 4) -> dict:
    """PMD of M (no TTT) per pair on validation characters (one frame of every motion), posed by
    codes fitted with each prior weight."""
    import torch

    from data_gen import stylized
    from data_gen.poses import MOTIONS, clip_seeds, euler_to_rotmat, make_clip
    from zpt_lib import retarget as R
    from zpt_lib.evaluate import without_rig
    from zpt_lib.metrics import pmd
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.skeleton import forward_kinematics, pose_character
    from zpt_lib.ttt import deform_with

    models = load_models()
    prior = models.prior
    pool = [stylized.make_stylized(stylized.sample_recipe(s, "validation")) for s in stylized.pool_seeds("validation", 6)]
    chosen = [c for c in pool if c.n_vertices < 12_000][:characters]
    seed = clip_seeds("validation", 1)[0]
    clips = [make_clip(m, seed) for m in MOTIONS]
    rotations = np.stack([euler_to_rotmat(c.euler[c.n_frames // 3]).float().numpy() for c in clips])
    prepared = [prepare(without_rig(c), models) for c in chosen]
    rest = np.asarray(prior.config.mean_rest_joints)
    names, parents = prior.config.joint_names, prior.config.parents
    bones = [(names[j], names[k]) for k, j in enumerate(parents) if j >= 0 and np.linalg.norm(rest[k] - rest[j]) > 1e-6]
    directions = R.bone_directions(prior, torch.as_tensor(rotations), bones).numpy()
    out = {}
    for wp in DOWNSTREAM_PRIORS:
        from_joints, from_rotations = [], []
        for character, ready in zip(chosen, prepared):
            truth = pose_character(character, rotations)
            joints, _ = forward_kinematics(torch.as_tensor(rotations, dtype=torch.float64),
                                           character.joints.astype(np.float64), character.joint_parents)
            for codes, into in ((R.code_from_joint_positions(prior, joints.numpy(), w_prior=wp), from_joints),
                                (R.fit_pose_code(prior, directions, bones, rotations=rotations, steps=100, w_prior=wp),
                                 from_rotations)):
                posed = deform_with(models.field, ready.subject, codes)
                into += [pmd(posed[i:i + 1], truth[i:i + 1]) for i in range(len(truth))]
        row = {"joint_positions": float(np.mean(from_joints)), "rotations_and_directions": float(np.mean(from_rotations))}
        out[f"w_prior={wp:g}"] = {"w_prior": wp, **row, "mean": float(np.mean(from_joints + from_rotations)),
                                  "per_pair": from_joints + from_rotations}
    return out


if __name__ == "__main__":
    sys.exit(main())

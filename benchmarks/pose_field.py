"""The pose field alone (no test-time training) and the pose prior, on what they never saw.

* ``bodies``: the dataset's test bodies (shape codes fitted by the shape module, as for any new
  character) x frames of held-out motion clips (seeds in the test range). GT: each body posed by
  LBS with the clip's own rotations. The pose code of a frame is the prior's encoding of it
  (``pmd``) or that code refined through the decoder (``pmd_refined_codes``); ``pmd_field_only``
  compares with the body posed by the code's own decoded rotations instead, which isolates M's
  error from the prior's. Beside them, the do-nothing reference (the rest mesh). Target: PMD <= 2.0.
* ``stylized``: unseen generated stylized characters (GT rig used only to pose the GT), same
  frames, no TTT: what TTT (issue 5) starts from.
* ``prior``: reconstruction error on every frame of the held-out clips.
* ``retargeting``: realdata clips (Knight, CesiumMan, the CMU BVH) fitted to pose codes; mean
  angle between their bones and the decoded pose's bones.
* the learning curve of the shipped checkpoint (PMD against training time) as a picture.

    python benchmarks/pose_field.py [--bodies 10] [--stylized 8] [--stride 6]

Writes benchmarks/results/pose_field.json and pose_field_curve.png.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._record import RESULTS, record  # noqa: E402

from zpt_lib.config import REALDATA  # noqa: E402
RETARGET_CASES = [("quaternius/KnightCharacter.glb", "HumanArmature|Walking"),
                  ("quaternius/KnightCharacter.glb", "HumanArmature|Run"),
                  ("khronos/CesiumMan.glb", "clip0"), ("cmu/131_01.bvh", None)]


def _pmd_suite(field, characters, shape_codes, rotations, codes, decoded):
    from zpt_lib.metrics import pmd
    from zpt_lib.pose import deform
    from zpt_lib.skeleton import pose_character

    rows = {"pmd": [], "pmd_field_only": [], "do_nothing": []}
    for c, s in zip(characters, shape_codes):
        target = pose_character(c, rotations)
        predicted = deform(field, c.vertices, s, codes)
        rows["pmd"].append(pmd(predicted, target))
        rows["pmd_field_only"].append(pmd(predicted, pose_character(c, decoded)))
        rows["do_nothing"].append(pmd(np.broadcast_to(c.vertices, target.shape), target))
    return {k: float(np.mean(v)) for k, v in rows.items()} | {"characters": len(characters), "poses": len(codes)}


def retargeting(prior) -> dict:
    from zpt_lib.io import read_gltf
    from zpt_lib.retarget import (
        code_from_motion,
        direction_error_degrees,
        motion_from_bvh,
        motion_from_gltf,
    )

    out = {}
    for file, clip in RETARGET_CASES:
        path = REALDATA / file
        motion = motion_from_bvh(path) if path.suffix == ".bvh" else motion_from_gltf(read_gltf(path), clip)
        codes, target = code_from_motion(prior, motion)
        err = direction_error_degrees(prior, codes, target.bones, target.directions)
        limbs = [i for i, (b, _) in enumerate(target.bones) if any(k in b for k in ("Arm", "Leg"))]
        out[f"{file}:{clip or 'all'}"] = {
            "frames": int(motion.n_frames), "codes": int(len(codes)), "convention": target.convention,
            "bones": len(target.bones), "mean_angle_deg": float(err.mean()),
            "limbs_mean_angle_deg": float(err[:, limbs].mean()), "p90_angle_deg": float(np.percentile(err, 90))}
    return out


def curve_picture(info: dict, do_nothing: float, path: Path):
    from matplotlib.figure import Figure

    curve = info["learning_curve"]
    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    ax.plot(np.asarray(curve["seconds"]) / 60, curve["pmd"], marker=".", label="pose field (held-out subset)")
    ax.axhline(do_nothing, color="grey", ls="--", label=f"do nothing ({do_nothing:.1f})")
    ax.axhline(2.0, color="green", ls=":", label="target 2.0")
    ax.set_yscale("log")
    ax.set_xlabel(f"training time (minutes; {info['trained_on']})")
    ax.set_ylabel("PMD x100")
    ax.set_title("Pose field: held-out PMD against training time")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", default=str(ROOT / "data" / "full"))
    parser.add_argument("--bodies", type=int, default=10)
    parser.add_argument("--stylized", type=int, default=8)
    parser.add_argument("--stride", type=int, default=6, help="every n-th frame of the held-out clips")
    parser.add_argument("--checkpoint", default=str(ROOT / "checkpoints" / "pose_human.pt"))
    args = parser.parse_args(argv)

    import torch

    from data_gen import stylized as sty
    from data_gen.build import load_character_file
    from data_gen.poses import euler_to_rotmat
    from zpt_lib.pose import load_pose_field
    from zpt_lib.prior import decode, encode, load_prior, reconstruction_error
    from zpt_lib.retarget import code_from_rotations
    from zpt_lib.shape import fit_character, load_shape
    from zpt_lib.train import held_out_clip_poses

    torch.manual_seed(0)
    checkpoints = ROOT / "checkpoints"
    shape_model, train_codes, _ = load_shape(checkpoints / "shape_human.pt")
    prior, _ = load_prior(checkpoints / "pose_prior_human.pt")
    field, info = load_pose_field(args.checkpoint)

    all_frames = euler_to_rotmat(held_out_clip_poses(2)).float().numpy()
    rotations = all_frames[:: args.stride]
    codes = encode(prior, rotations)
    refined = code_from_rotations(prior, rotations, refine_steps=100)
    decoded = decode(prior, codes)

    data = Path(args.data)
    manifest = json.loads((data / "manifest.json").read_text())
    bodies = [load_character_file(data / e["file"]) for e in manifest["bodies"]["validation"][: args.bodies]]
    body_codes = [fit_character(shape_model, b, init=train_codes).code for b in bodies]
    metrics = {"bodies": _pmd_suite(field, bodies, body_codes, rotations, codes, decoded)}
    metrics["bodies"]["pmd_refined_codes"] = _pmd_suite(field, bodies, body_codes, rotations, refined,
                                                        decode(prior, refined))["pmd"]
    characters = [sty.make_stylized(sty.sample_recipe(s, "test")) for s in sty.pool_seeds("test", args.stylized)]
    char_codes = [fit_character(shape_model, c, init=train_codes).code for c in characters]
    metrics["stylized_no_ttt"] = _pmd_suite(field, characters, char_codes, rotations, codes, decoded)
    metrics["prior"] = {"held_out_clips": reconstruction_error(prior, all_frames), "frames": len(all_frames)}
    metrics["retargeting"] = retargeting(prior)
    metrics["checkpoint"] = {"trained_seconds": info["trained_seconds"], "trained_on": info["trained_on"],
                             "steps": info["train_config"]["steps"]}
    curve_picture(info, metrics["bodies"]["do_nothing"], RESULTS / "pose_field_curve.png")
    path = record("pose_field", metrics)
    b, s = metrics["bodies"], metrics["stylized_no_ttt"]
    print(f"{'suite':<22}{'PMD':>8}{'refined':>9}{'M only':>8}{'do nothing':>12}")
    print(f"{'test bodies':<22}{b['pmd']:>8.2f}{b['pmd_refined_codes']:>9.2f}{b['pmd_field_only']:>8.2f}{b['do_nothing']:>12.2f}")
    print(f"{'stylized, no TTT':<22}{s['pmd']:>8.2f}{'':>9}{s['pmd_field_only']:>8.2f}{s['do_nothing']:>12.2f}")
    print("prior on held-out clips:", metrics["prior"]["held_out_clips"])
    for k, v in metrics["retargeting"].items():
        print(f"retarget {k}: {v['frames']} frames, mean bone angle {v['mean_angle_deg']:.1f} deg "
              f"(limbs {v['limbs_mean_angle_deg']:.1f})")
    print("wrote", path)


if __name__ == "__main__":
    main()

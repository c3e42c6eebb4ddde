"""Every rig of the developer set as a pose source: how it maps, and how well its clips come through.

For each rigged file in ``examples/realdata`` (humanoids on the human prior, animals on the quadruped
prior) and the CMU BVH: the chains mapped and missing, how (structure, names as hints, names alone),
and for its clips the mean bone-direction error (degrees) between the source rig's own clip frames
(retargeted onto our skeleton) and our skeleton posed by the pose code fitted to them, averaged over
up to ``--frames`` frames of every clip. A rig is usable when it maps; goal: all usable, and a mean
error of at most 10 degrees per rig.

    python benchmarks/retarget.py            # -> benchmarks/results/retarget.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._record import record  # noqa: E402
from zpt_lib.config import REALDATA  # noqa: E402

QUADRUPEDS = ("quaternius/Husky.glb", "quaternius/Wolf.glb", "khronos/Fox.glb")
GOAL_DEGREES = 10.0


def sources():
    files = sorted(p.relative_to(REALDATA).as_posix() for p in REALDATA.rglob("*.glb"))
    return files + sorted(p.relative_to(REALDATA).as_posix() for p in REALDATA.rglob("*.bvh"))


def motions(name, frames_per_clip):
    """(clip name, SourceMotion) of every clip of a file (one motion for a BVH)."""
    from zpt_lib import retarget as R
    from zpt_lib.io import read_gltf

    if name.endswith(".bvh"):
        from zpt_lib.bvh import read_bvh

        n = read_bvh(REALDATA / name).n_frames
        yield "all", R.motion_from_bvh(REALDATA / name, frames=np.linspace(0, n - 1, 4 * frames_per_clip).astype(int))
        return
    rig = read_gltf(REALDATA / name)
    for clip in rig.clips:
        times = np.linspace(0, rig.clip_duration(clip), frames_per_clip)
        yield clip, R.motion_from_gltf(rig, clip, times)
    if not rig.clips:
        yield None, None


def measure(name, priors, frames_per_clip):
    from zpt_lib import retarget as R

    category = "quadruped" if name in QUADRUPEDS else "human"
    prior = priors[category]
    row = {"category": category, "clips": 0}
    errors, worst = [], {}
    for clip, motion in motions(name, frames_per_clip):
        if clip is None:
            row["note"] = "no animation clips: nothing to take a pose from"
            break
        try:
            codes, target = R.code_from_motion(prior, motion)
        except R.UnmappedJointsError as err:
            return {**row, "usable": False, "error": str(err)}
        err = R.direction_error_degrees(prior, codes, target.bones, target.directions)
        errors.append(err.mean())
        for (bone, end), e in zip(target.bones, err.mean(0)):
            worst[f"{bone}->{end}"] = max(worst.get(f"{bone}->{end}", 0.0), float(e))
        row.update(how=target.how, missing=target.missing)
        row["clips"] += 1
    if errors:
        row.update(usable=True, mean_error_deg=float(np.mean(errors)),
                   worst_bones=dict(sorted(worst.items(), key=lambda kv: -kv[1])[:3]),
                   meets_goal=bool(np.mean(errors) <= GOAL_DEGREES))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=8, help="frames taken from each clip")
    args = ap.parse_args(argv)
    from tqdm.auto import tqdm

    from zpt_lib.config import REPO_ROOT
    from zpt_lib.prior import load_prior

    priors = {c: load_prior(REPO_ROOT / "checkpoints" / f"pose_prior_{c}.pt")[0] for c in ("human", "quadruped")}
    rows = {name: measure(name, priors, args.frames) for name in tqdm(sources(), desc="rigs")}
    measured = [r for r in rows.values() if "mean_error_deg" in r or "error" in r]
    usable = [r for r in measured if r.get("usable")]
    print(f"{'rig':46s} {'how':48s} {'missing':18s} {'clips':>5s} {'error':>7s}")
    for name, r in rows.items():
        error = f"{r['mean_error_deg']:6.1f}°" if "mean_error_deg" in r else ("  -" if r.get("usable", True) else " FAILS")
        print(f"{name:46s} {r.get('how', r.get('note', r.get('error', '')))[:48]:48s} "
              f"{', '.join(r.get('missing', [])) or '-':18s} {r['clips']:5d} {error}")
    share = len(usable) / max(len(measured), 1)
    met = [n for n, r in rows.items() if r.get("meets_goal")]
    print(f"usable as pose sources: {len(usable)} of {len(measured)} rigs with clips ({100 * share:.0f}%); "
          f"mean error <= {GOAL_DEGREES:.0f} degrees: {len(met)} of {len(usable)}")
    record("retarget", {"rigs": rows, "usable_share": share, "rigs_with_clips": len(measured),
                        "goal_degrees": GOAL_DEGREES, "meeting_goal": met, "frames_per_clip": args.frames})
    return 0


if __name__ == "__main__":
    sys.exit(main())

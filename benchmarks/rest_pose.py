"""How the real humanoids rest, and whether the joints M finds on them say so.

Our model reads every character's rest as a T-pose. For each rigged humanoid of the developer
set (``zpt_lib.evaluate.REAL_HUMANOIDS``) this reports, per side:

* the upper arm's angle below horizontal in the rig's own rest pose (GT; the rig read by its
  structure as any pose source is: ``zpt_lib.retarget.rest_pose_kind``), and the thigh's angle out
  from straight down;
* the same two angles implied by the joints M finds on the bare mesh (``Prepared.subject.joints``:
  shoulder to elbow, hip to knee), i.e. what an "estimate the rest pose and undo it" step could
  start from.

This reads the real suite's files to *describe* them (no setting is chosen here).

    python benchmarks/rest_pose.py      # -> benchmarks/results/rest_pose.json
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

SIDES = ("Left", "Right")


def thigh_out_from_down(hip, knee) -> float:
    d = np.asarray(knee, float) - np.asarray(hip, float)
    return float(np.degrees(np.arccos(np.clip(-d[1] / (np.linalg.norm(d) + 1e-12), -1.0, 1.0))))


def angles(positions, index) -> dict:
    """Both sides' upper-arm and thigh angles of joint ``positions`` (our frame), ``index`` mapping
    our joint names to rows of ``positions`` (None where a joint is missing)."""
    from zpt_lib.retarget import below_horizontal_degrees

    out = {}
    for side in SIDES:
        arm, fore = index.get(f"{side}Arm"), index.get(f"{side}ForeArm")
        hip, knee = index.get(f"{side}UpLeg"), index.get(f"{side}Leg")
        out[f"{side} arm"] = None if arm is None or fore is None else below_horizontal_degrees(positions[arm],
                                                                                                positions[fore])
        out[f"{side} thigh"] = None if hip is None or knee is None else thigh_out_from_down(positions[hip],
                                                                                            positions[knee])
    return out


def gt_angles(character) -> dict:
    """The rig's rest angles, in our frame (y up), its joints read by structure."""
    from zpt_lib.retarget import map_source_joints, motion_at_rest, rest_in_our_frame

    motion = motion_at_rest(character.meta["rig"])  # some files have no clips
    found = map_source_joints(motion)
    return angles(rest_in_our_frame(found, motion), found.mapping)


def found_angles(joints, names) -> dict:
    """The same angles of the joints M finds (J, 3), our joint order and frame."""
    return angles(joints, {n: i for i, n in enumerate(names)})


def main() -> int:
    from zpt_lib.evaluate import REAL_HUMANOIDS, real_characters, without_rig
    from zpt_lib.pipeline import load_models, prepare

    models = load_models()
    names = models.prior.config.joint_names
    rows = []
    print(f"{'character':36s} {'arms below horizontal (L, R): rig / M':>40s} {'thighs out (L, R): rig / M':>32s}")
    for character in real_characters(REAL_HUMANOIDS):
        joints = np.asarray(prepare(without_rig(character), models).subject.joints)[0]
        row = {"character": character.name, "rig": gt_angles(character), "found by M": found_angles(joints, names)}
        rows.append(row)
        show = lambda a: "  -" if a is None else f"{a:4.0f}"  # noqa: E731
        g, f = row["rig"], row["found by M"]
        print(f"{character.name[:36]:36s} {show(g['Left arm'])} {show(g['Right arm'])} / {show(f['Left arm'])} "
              f"{show(f['Right arm'])}            {show(g['Left thigh'])} {show(g['Right thigh'])} / "
              f"{show(f['Left thigh'])} {show(f['Right thigh'])}")
    print("written", record("rest_pose", {"characters": rows, "angles": "degrees; arms: below horizontal (90 = "
                                          "straight down, negative = above); thighs: out from straight down"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

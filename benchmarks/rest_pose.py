"""How the real humanoids rest, and whether the joints M finds on them say so.

Our model reads every character's rest as a T-pose. For each rigged humanoid of the developer
set (``zpt_lib.evaluate.REAL_HUMANOIDS``) this reports, per side:

* the upper arm's angle below horizontal in the rig's own rest pose (GT; the rig read by its
  structure as any pose source is: ``zpt_lib.retarget.rest_pose_kind``), and the thigh's angle out
  from straight down;
* the same two angles implied by the joints M finds on the bare mesh (``Prepared.subject.joints``:
  shoulder to elbow, hip to knee): M learnt joints on T-posed bodies only, and they say little;
* the same two angles of the rest estimate ``zpt transfer`` now makes (``Prepared.rest``,
  :func:`zpt_lib.rest.estimate_rest`: the driving body fitted to the mesh), with its error against
  the rig per side (its settings were chosen on the validation pool, ``benchmarks/rest_estimate.py``).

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


def estimated_angles(estimate) -> dict:
    """The same angles of a :class:`zpt_lib.rest.RestEstimate`'s limb directions."""
    from zpt_lib.retarget import below_horizontal_degrees

    direction = {joint: d for (joint, _), d in zip(estimate.bones, estimate.directions)}
    origin = np.zeros(3)
    return {f"{side} {limb}": measure(origin, direction[f"{side}{joint}"]) for side in SIDES
            for limb, joint, measure in (("arm", "Arm", below_horizontal_degrees), ("thigh", "UpLeg", thigh_out_from_down))}


def main() -> int:
    from zpt_lib.evaluate import REAL_HUMANOIDS, real_characters, without_rig
    from zpt_lib.pipeline import load_models, prepare

    models = load_models()
    names = models.prior.config.joint_names
    rows = []
    show = lambda a: "  -" if a is None else f"{a:4.0f}"  # noqa: E731
    print(f"{'character':36s} {'arms below horizontal (L, R): rig / M / estimate':>50s} "
          f"{'thighs out (L, R): rig / M / estimate':>42s}")
    for character in real_characters(REAL_HUMANOIDS):
        prepared = prepare(without_rig(character), models)
        joints = np.asarray(prepared.subject.joints)[0]
        row = {"character": character.name, "rig": gt_angles(character), "found by M": found_angles(joints, names),
               "estimated": estimated_angles(prepared.rest)}
        rows.append(row)
        g, f, e = row["rig"], row["found by M"], row["estimated"]
        line = [f"{character.name[:36]:36s}"]
        for limb in ("arm", "thigh"):
            line.append(" / ".join(f"{show(r[f'Left {limb}'])} {show(r[f'Right {limb}'])}" for r in (g, f, e)))
        print(line[0], f"{line[1]:>50s}", f"{line[2]:>42s}")
    errors = {limb: [abs(r["estimated"][f"{side} {limb}"] - r["rig"][f"{side} {limb}"]) for r in rows
                     for side in ("Left", "Right") if r["rig"][f"{side} {limb}"] is not None] for limb in ("arm", "thigh")}
    summary = {limb: {"mean_abs_error": float(np.mean(v)), "median_abs_error": float(np.median(v)), "n": len(v)}
               for limb, v in errors.items()}
    print("estimate against the rig, mean |error|: " + ", ".join(f"{k} {v['mean_abs_error']:.1f} degrees (median "
                                                                  f"{v['median_abs_error']:.1f}, {v['n']} limbs)"
                                                                  for k, v in summary.items()))
    print("written", record("rest_pose", {"characters": rows, "estimate_error_degrees": summary,
                                          "angles": "degrees; arms: below horizontal (90 = straight down, negative = "
                                                    "above); thighs: out from straight down"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Bodies at a drawn rest (#18 item 2): the rests real characters come in, not only the T-pose.

Real characters rest with their arms hanging 0-60 degrees below horizontal, elbows and knees a
little bent, feet apart. :func:`rested_body` poses a rigged body by its own rig into such a rest
and normalises it as a loaded file is (height 1, feet at y = 0). Training the pose field on such
bodies, with the target pose still absolute (the body posed from its T-pose), is one of the
issue's two routes; the other estimates the rest and undoes it (:mod:`zpt_lib.rest`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zpt_lib.character import Character
from zpt_lib.geometry import Similarity, normalise
from zpt_lib.rest import rest_rotations
from zpt_lib.skeleton import lbs

#: The range each rest angle is drawn from, in degrees (``zpt_lib.rest.rest_rotations``' arguments):
#: upper arms below horizontal, elbows bent forward, thighs out to the side, knees bent.
REST_RANGES = {"arms": (0.0, 60.0), "elbows": (0.0, 15.0), "thighs": (0.0, 10.0), "knees": (0.0, 10.0)}


def draw_rest(rng: np.random.Generator) -> dict:
    """One rest's angles (degrees), each uniform in :data:`REST_RANGES`."""
    return {k: float(rng.uniform(*r)) for k, r in REST_RANGES.items()}


@dataclass
class RestedBody:
    """A rigged body at a drawn rest, normalised; ``t_pose``: the same body at its T-pose in that
    frame (what an absolute target pose is applied to); ``transform``: the normalising similarity
    from the body's own frame."""

    body: Character
    t_pose: Character
    transform: Similarity
    angles: dict


def rested_body(character: Character, angles: dict, name: str | None = None) -> RestedBody:
    """``character`` (T-posed, with its rig) posed into the rest ``angles`` and normalised."""
    if character.skin_weights is None or character.joints is None or character.joint_names is None:
        raise ValueError(f"{character.name}: a drawn rest needs a rig (skin weights, joints, joint names)")
    rotations = rest_rotations(list(character.joint_names), **angles)
    posed, joints = lbs(character.vertices.astype(np.float64), character.skin_weights.astype(np.float64),
                        rotations, character.joints.astype(np.float64), character.joint_parents)
    vertices, transform = normalise(posed[0].numpy().astype(np.float32))  # as a loaded file is
    rig = {"parts": character.parts, "skin_weights": character.skin_weights, "joint_names": character.joint_names,
           "joint_parents": character.joint_parents}
    name = name or f"{character.name}_rest"
    body = Character(vertices, character.faces, name=name, joints=transform.to_normalised(joints[0].numpy()),
                     meta={**character.meta, "rest_degrees": angles}, **rig)
    t_pose = Character(transform.to_normalised(character.vertices), character.faces, name=f"{name}_t_pose",
                       joints=transform.to_normalised(character.joints), meta=character.meta, **rig)
    return RestedBody(body, t_pose, transform, angles)

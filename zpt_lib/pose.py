"""The implicit pose deformation field (paper Sec. 3.2; design 4.2): ``M([x, s, m]) -> dx``.

For a surface point ``x`` of a character in rest pose, its shape code ``s`` (from the shape
module) and a pose code ``m`` (from the pose prior), M returns the offset that moves ``x`` to its
place in pose ``m``. Trained on body pairs made on the fly with ``||dx_hat - dx||^2``.

The paper leaves M's inside open (an MLP). A plain MLP on [x, s, m] (:class:`PaperFieldConfig`, kept
for comparison) learns slowly on two CPU cores and, reading the raw shape code, generalises poorly
to stylized characters, whose codes lie far from any body's: trained on the same pairs for the same
steps as ours, its PMD without test-time training is 3.91 against our 2.27 on the stylized suite
(``zpt eval``'s ``paper_mlp_field`` row). So our M keeps the paper's inputs and output but is built
from pieces that learn fast and read the character through the shape module's point features (the embedding ``e = F([x, s])``
and the part probabilities ``P(e)``, which were trained to carry over to unlabelled stylized
characters, notebook 03):

* ``W(e, P(e))``: soft skinning weights of the point over the body skeleton's joints;
* ``A(e, P(e))``: for each joint, an attention over the character's own surface points, whose
  weighted mean is the joint (so joints follow the character's proportions, not a mean body);
* the prior's decoder (frozen) turns ``m`` into joint rotations; forward kinematics turns them
  and the joints into one rigid motion per joint, blended by ``W`` (linear blend skinning);
* ``R(e, P(e), m)``: a residual offset MLP whose last layer starts at zero, for what blending
  cannot express.

Nothing here reads a rig of the character: weights and joints come from its surface and shape
code, so an unrigged stylized character is deformed the same way (with the artefacts test-time
training then removes). On the training bodies ``W`` and the joints also get the bodies' own
skinning weights and joints as auxiliary targets, which speeds learning up a lot.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class PoseFieldConfig:
    prior: dict  # the PriorConfig (as a dict) of the prior whose decoder M embeds
    shape: dict  # the ShapeConfig (as a dict) of the shape decoder whose features M reads
    hidden: int = 256
    weight_layers: int = 4
    residual_layers: int = 3
    joint_hidden: int = 128
    w_offsets: float = 1.0
    w_weights: float = 0.02
    w_joints: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class PaperFieldConfig:
    """The paper's M as written (Sec. 3.2, Fig. 3): one plain MLP from ``[x, s, m]`` to ``dx``,
    trained with Eq. 4 alone (the squared offset error *summed* over the points; no skinning
    weights, joints or residual). The paper gives no widths: 5 hidden layers of 256 (SiLU), about
    the cost per step of our M on 2 cores. Shipped as ``checkpoints/pose_paper_mlp_<category>.pt``
    to be compared with ours (notebook 04, the ``paper_mlp_field`` row of ``zpt eval``)."""

    code_dim: int  # the shape code's size (the shape module's)
    latent_dim: int  # the pose code's size (the prior's)
    hidden: int = 256
    layers: int = 5

    def to_dict(self) -> dict:
        return asdict(self)


#: The paper's learning rate for M (Sec. 4.2; ours: 1e-3). The rest of the schedule is ours.
PAPER_FIELD_LR = 3e-4


def paper_field_config(prior, shape_model) -> PaperFieldConfig:
    return PaperFieldConfig(code_dim=shape_model.config.code_dim, latent_dim=prior.config.latent_dim)


def build_pose_field(config, prior=None, shape_model=None):
    """M as a torch module: :class:`zpt_lib.nets.PoseField` for a :class:`PoseFieldConfig`, whose
    ``prior`` and ``shape_model`` (trained modules) are copied in, frozen (without them left
    untrained, to be loaded from a checkpoint); :class:`zpt_lib.nets.PaperPoseField` for a
    :class:`PaperFieldConfig` (which needs neither)."""
    from zpt_lib.nets import PaperPoseField, PoseField

    if isinstance(config, PaperFieldConfig):
        return PaperPoseField(config)
    return PoseField(config, prior, shape_model)


def is_paper_field(field) -> bool:
    return isinstance(field.config, PaperFieldConfig)


def paper_field_loss(out: dict, offsets) -> dict:
    """Eq. 4: ``sum_x ||dx_hat - dx||^2`` over each pair's points, averaged over the pairs."""
    offsets_term = ((out["offsets"] - offsets) ** 2).sum(-1).sum(-1).mean()
    return {"offsets": offsets_term, "total": offsets_term}


def pose_field_loss(out: dict, offsets, weights=None, joints=None, config: PoseFieldConfig | None = None) -> dict:
    """``||dx_hat - dx||^2`` (sum over xyz, mean over points) and, where the rig is known (training
    bodies), the auxiliary skinning-weight cross-entropy and joint error. Each term weighted."""
    cfg = config
    terms = {"offsets": cfg.w_offsets * ((out["offsets"] - offsets) ** 2).sum(-1).mean()}
    if weights is not None and cfg.w_weights > 0:
        terms["weights"] = cfg.w_weights * -(weights * (out["weights"] + 1e-8).log()).sum(-1).mean()
    if joints is not None and cfg.w_joints > 0:
        terms["joints"] = cfg.w_joints * ((out["joints"] - joints) ** 2).sum(-1).mean()
    terms["total"] = sum(terms.values())
    return terms


def character_joints(field, vertices, shape_code, chunk: int = 20000):
    """The joints (1, J, 3) M finds on a character, pooled over all its ``vertices``."""
    import torch

    x = torch.as_tensor(np.asarray(vertices, np.float32))[None]
    s = torch.as_tensor(np.asarray(shape_code, np.float32)).reshape(1, -1)
    with torch.no_grad():
        feats = torch.cat([field.features(x[:, a:a + chunk], s) for a in range(0, x.shape[1], chunk)], dim=1)
        return field.joints(x, feats)


def deform(field, vertices, shape_code, pose_codes, chunk: int = 20000) -> np.ndarray:
    """Posed vertices (B, N, 3) of rest ``vertices`` (N, 3) for each pose code (B, latent)."""
    import torch

    if is_paper_field(field):
        return deform_plain(field, vertices, shape_code, pose_codes, chunk)
    pose_codes = np.asarray(pose_codes, np.float32).reshape(-1, field.prior.config.latent_dim)
    joints = character_joints(field, vertices, shape_code, chunk)
    x = torch.as_tensor(np.asarray(vertices, np.float32))
    s = torch.as_tensor(np.asarray(shape_code, np.float32)).reshape(1, -1).expand(len(pose_codes), -1)
    m = torch.as_tensor(pose_codes)
    out = np.empty((len(pose_codes), len(x), 3), np.float32)
    B = len(m)
    with torch.no_grad():
        for a in range(0, len(x), chunk):
            # the shape features and skinning weights do not depend on the pose: once per chunk
            x1 = x[a:a + chunk][None]
            feats = field.features(x1, s[:1])
            weights = torch.softmax(field.head("W", feats), dim=-1)
            xs, fs = x1.expand(B, -1, -1), feats.expand(B, -1, -1)
            skinned = field.skin(xs, fs, m, joints.expand(B, -1, -1), weights=weights.expand(B, -1, -1))[0]
            out[:, a:a + chunk] = (skinned + field.residual(fs, m)).numpy()
    return out


def deform_plain(field, vertices, shape_code, pose_codes, chunk: int = 20000) -> np.ndarray:
    """:func:`deform` for the paper's plain MLP field: each vertex plus ``M([x, s, m])``."""
    import torch

    pose_codes = np.asarray(pose_codes, np.float32).reshape(-1, field.config.latent_dim)
    B = len(pose_codes)
    x = torch.as_tensor(np.asarray(vertices, np.float32))
    s = torch.as_tensor(np.asarray(shape_code, np.float32)).reshape(1, -1).expand(B, -1)
    m = torch.as_tensor(pose_codes)
    out = np.empty((B, len(x), 3), np.float32)
    with torch.no_grad():
        for a in range(0, len(x), chunk):
            x1 = x[a:a + chunk][None].expand(B, -1, -1)
            out[:, a:a + chunk] = (x1 + field(x1, s, m)["offsets"]).numpy()
    return out


#: the checkpoint ``kind`` of each field
FIELD_KINDS = {PoseFieldConfig: "pose_field", PaperFieldConfig: "paper_mlp_field"}


def save_pose_field(path, field, info: dict):
    from zpt_lib.checkpoints import save_checkpoint

    kind = FIELD_KINDS[type(field.config)]
    return save_checkpoint(path, field.state_dict(), {"kind": kind, "config": field.config.to_dict(), **info})


def load_pose_field(path):
    """Load a pose-field checkpoint, ours (its prior decoder included) or the paper's plain MLP
    (by the ``kind`` in its JSON): returns ``(field, info)``."""
    from zpt_lib.checkpoints import load_state, read_config, read_info

    paper = read_info(path).get("kind") == FIELD_KINDS[PaperFieldConfig]
    config, info = read_config(path, PaperFieldConfig if paper else PoseFieldConfig,
                               "the paper's MLP pose field" if paper else "a pose field")
    field = build_pose_field(config)
    load_state(field, path)
    field.eval()
    return field, info

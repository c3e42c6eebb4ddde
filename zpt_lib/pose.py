"""The implicit pose deformation field (paper Sec. 3.2; design 4.2): ``M([x, s, m]) -> dx``.

For a surface point ``x`` of a character in rest pose, its shape code ``s`` (from the shape
module) and a pose code ``m`` (from the pose prior), M returns the offset that moves ``x`` to its
place in pose ``m``. Trained on body pairs made on the fly with ``||dx_hat - dx||^2``.

The paper leaves M's inside open (an MLP). A plain MLP on [x, s, m] learns slowly on two CPU cores
(measured here: PMD 11.9 after 8 minutes, far from the 2.0 we aim at), and an MLP on
the raw shape code generalises poorly to stylized characters, whose codes lie far from any
body's. So our M keeps the paper's inputs and output but is built from pieces that learn fast and
read the character through the shape module's point features (the embedding ``e = F([x, s])``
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


def build_pose_field(config: PoseFieldConfig, prior=None, shape_model=None):
    """M as a torch module. ``prior`` and ``shape_model``: trained modules whose weights are
    copied in (frozen); without them they are left untrained (to be loaded from a checkpoint)."""
    import torch
    from torch import nn

    from zpt_lib.prior import PriorConfig, build_prior
    from zpt_lib.shape import ShapeConfig, _mlp, build_model
    from zpt_lib.skeleton import forward_kinematics

    class PoseField(nn.Module):
        def __init__(self, cfg: PoseFieldConfig):
            super().__init__()
            self.config = cfg
            pcfg, scfg = PriorConfig(**cfg.prior), ShapeConfig(**cfg.shape)
            self.prior, self.shape = build_prior(pcfg), build_model(scfg)
            for frozen, trained in ((self.prior, prior), (self.shape, shape_model)):
                if trained is not None:
                    frozen.load_state_dict(trained.state_dict())
                frozen.requires_grad_(False)
            self.parents = list(pcfg.parents)
            n_joints = len(pcfg.joint_names)
            feats = scfg.embed_dim + scfg.n_parts
            h = cfg.hidden
            self.W = _mlp([feats] + [h] * cfg.weight_layers + [n_joints], nn)
            self.A = _mlp([feats, cfg.joint_hidden, cfg.joint_hidden, n_joints], nn)
            self.R = _mlp([feats + pcfg.latent_dim] + [h] * cfg.residual_layers + [3], nn)
            nn.init.zeros_(self.R[-1].weight)  # start as "no residual"
            nn.init.zeros_(self.R[-1].bias)

        def head(self, name, x, params=None, start=0, stop=None):
            """Run head ``name`` ("W", "A" or "R"), or its layers ``start:stop`` only. A layer whose
            weights are in ``params`` ({"W.6.weight": (B, out, in), ...}) uses, for each of the B
            items, that item's own copy (test-time training); the others use the module's."""
            seq = getattr(self, name)
            for i in range(start, len(seq) if stop is None else stop):
                layer, key = seq[i], f"{name}.{i}"
                if params is not None and f"{key}.weight" in params:
                    w, b = params[f"{key}.weight"], params[f"{key}.bias"]
                    x = torch.baddbmm(b[:, None, :], x, w.transpose(1, 2))
                else:
                    x = layer(x)
            return x

        def features(self, x, s):
            """The shape module's view of each point: ``[e, P(e)]`` (B, N, embed + parts)."""
            e = self.shape.embed(x, s)
            return torch.cat([e, torch.softmax(self.shape.P(e), dim=-1)], dim=-1)

        def joints(self, x, feats):
            """Each joint as an attention-weighted mean of the points ``x`` (B, N, 3) -> (B, J, 3)."""
            attention = torch.softmax(self.A(feats), dim=1)  # over the points
            return torch.einsum("bnj,bnc->bjc", attention, x)

        def joint_motions(self, m, joints):
            """``(rotations, transforms)``: the joint rotations the prior decodes from ``m`` and the
            rigid motion of each joint about ``joints`` (forward kinematics)."""
            rotations = self.prior.decode(m)
            _, transforms = forward_kinematics(rotations, joints, self.parents)
            return rotations, transforms

        def skin(self, x, feats, m, joints, params=None, weights=None, motions=None):
            """The blended rigid motions: ``(skinned points, weights, rotations)``. ``weights`` and
            ``motions`` (:meth:`joint_motions`) may be given when already known: neither depends
            on the points' positions, and the motions not on the weights."""
            if weights is None:
                weights = torch.softmax(self.head("W", feats, params), dim=-1)
            rotations, transforms = self.joint_motions(m, joints) if motions is None else motions
            blended = torch.einsum("bnj,bjrc->bnrc", weights, transforms[..., :3, :])
            skinned = (blended[..., :3] @ x.unsqueeze(-1)).squeeze(-1) + blended[..., 3]
            return skinned, weights, rotations

        def residual_input(self, feats, m):
            return torch.cat([feats, m[:, None, :].expand(-1, feats.shape[1], -1)], -1)

        def residual(self, feats, m, params=None):
            return self.head("R", self.residual_input(feats, m), params)

        def forward(self, x, s, m, joints=None, feats=None, params=None):
            """x (B, N, 3) rest points, s (B, code), m (B, latent) -> a dict with ``offsets`` (B, N, 3),
            ``weights`` (B, N, J), ``joints`` (B, J, 3), ``rotations`` (B, J, 3, 3), ``residual``.
            ``joints``: precomputed from the whole character (see :func:`deform`); by default they
            are pooled over ``x`` itself. ``feats``: :meth:`features` of ``x``, when already known.
            ``params``: per-item copies of the W and R heads (see :meth:`head`)."""
            feats = self.features(x, s) if feats is None else feats
            if joints is None:
                joints = self.joints(x, feats)
            skinned, weights, rotations = self.skin(x, feats, m, joints, params)
            residual = self.residual(feats, m, params)
            return {"offsets": skinned - x + residual, "weights": weights, "joints": joints,
                    "rotations": rotations, "residual": residual}

    return PoseField(config)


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


def save_pose_field(path, field, info: dict):
    from zpt_lib.checkpoints import save_checkpoint

    return save_checkpoint(path, field.state_dict(), {"kind": "pose_field", "config": field.config.to_dict(), **info})


def load_pose_field(path):
    """Load a pose-field checkpoint (its prior decoder included): returns ``(field, info)``."""
    from zpt_lib.checkpoints import load_state, read_config

    config, info = read_config(path, PoseFieldConfig, "a pose field")
    field = build_pose_field(config)
    load_state(field, path)
    field.eval()
    return field, info

"""The implicit pose deformation field (paper Sec. 3.2; design 4.2): ``M([x, s, m]) -> dx``.

For a surface point ``x`` of a character in rest pose, its shape code ``s`` (from the shape
module) and a pose code ``m`` (from the pose prior), M returns the offset that moves ``x`` to its
place in pose ``m``. Trained on body pairs made on the fly with ``||dx_hat - dx||^2``.

The paper leaves M's inside open (an MLP). A plain MLP on [x, s, m] learns slowly on two CPU cores
(``../shared/REFERENCE.md``: PMD 11.9 after 8 minutes, far from the 2.0 we aim at), so our M is
built from parts that each learn fast, while keeping the paper's interface and its rig-free use:

* ``W([x, s])``: soft skinning weights of the point over the body skeleton's joints;
* ``J(s)``: the character's implicit rest joints (mean body + an offset predicted from ``s``);
* the prior's decoder (frozen) turns ``m`` into joint rotations, forward kinematics turns them
  and ``J(s)`` into one rigid transform per joint, blended by ``W`` (linear blend skinning);
* ``R([x, s, m])``: a residual offset MLP whose last layer starts at zero, for what blending
  cannot express.

Nothing here reads a rig of the character: weights and joints are predicted from its shape code,
so an unrigged stylized character is deformed the same way (with the artefacts test-time training
then removes). On the training bodies, ``W`` and ``J`` also get the bodies' own skinning weights
and joints as auxiliary targets, which speeds learning up a lot.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class PoseFieldConfig:
    prior: dict  # the PriorConfig (as a dict) of the prior whose decoder M embeds
    code_dim: int = 64
    hidden: int = 256
    n_frequencies: int = 4
    weight_layers: int = 4
    residual_layers: int = 4
    w_offsets: float = 1.0
    w_weights: float = 0.02
    w_joints: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)


def build_pose_field(config: PoseFieldConfig, prior=None):
    """M as a torch module. ``prior``: a trained pose prior whose decoder weights are copied in
    (frozen); without it the decoder is left untrained (to be loaded from a checkpoint)."""
    import torch
    from torch import nn

    from zpt_lib.prior import PriorConfig, build_prior
    from zpt_lib.shape import _mlp, positional_encoding
    from zpt_lib.skeleton import forward_kinematics

    class PoseField(nn.Module):
        def __init__(self, cfg: PoseFieldConfig):
            super().__init__()
            self.config = cfg
            pcfg = PriorConfig(**cfg.prior)
            self.prior = build_prior(pcfg)
            if prior is not None:
                self.prior.load_state_dict(prior.state_dict())
            self.prior.requires_grad_(False)
            self.parents = list(pcfg.parents)
            n_joints = len(pcfg.joint_names)
            pe = 3 * (1 + 2 * cfg.n_frequencies)
            h = cfg.hidden
            self.W = _mlp([pe + cfg.code_dim] + [h] * cfg.weight_layers + [n_joints], nn)
            self.J = _mlp([cfg.code_dim, h, h, 3 * n_joints], nn)
            self.R = _mlp([pe + cfg.code_dim + pcfg.latent_dim] + [h] * cfg.residual_layers + [3], nn)
            for head in (self.J, self.R):  # start as "mean joints" and "no residual"
                nn.init.zeros_(head[-1].weight)
                nn.init.zeros_(head[-1].bias)

        def forward(self, x, s, m):
            """x (B, N, 3) rest points, s (B, code_dim), m (B, latent) -> a dict with ``offsets``
            (B, N, 3), ``weights`` (B, N, J), ``joints`` (B, J, 3), ``rotations`` (B, J, 3, 3)."""
            n = x.shape[1]
            px = positional_encoding(x, self.config.n_frequencies)
            s_n = s[:, None, :].expand(-1, n, -1)
            weights = torch.softmax(self.W(torch.cat([px, s_n], -1)), dim=-1)
            joints = self.prior.mean_rest_joints + self.J(s).reshape(len(s), -1, 3)
            rotations = self.prior.decode(m)
            _, transforms = forward_kinematics(rotations, joints, self.parents)
            blended = torch.einsum("bnj,bjrc->bnrc", weights, transforms[..., :3, :])
            skinned = (blended[..., :3] @ x.unsqueeze(-1)).squeeze(-1) + blended[..., 3]
            residual = self.R(torch.cat([px, s_n, m[:, None, :].expand(-1, n, -1)], -1))
            return {"offsets": skinned - x + residual, "weights": weights, "joints": joints,
                    "rotations": rotations, "residual": residual}

    return PoseField(config)


def pose_field_loss(out: dict, offsets, weights=None, joints=None, config: PoseFieldConfig | None = None) -> dict:
    """``||dx_hat - dx||^2`` (sum over xyz, mean over points) and, where the rig is known (training
    bodies), the auxiliary skinning-weight cross-entropy and rest-joint error. Each term weighted."""
    cfg = config
    terms = {"offsets": cfg.w_offsets * ((out["offsets"] - offsets) ** 2).sum(-1).mean()}
    if weights is not None and cfg.w_weights > 0:
        terms["weights"] = cfg.w_weights * -(weights * (out["weights"] + 1e-8).log()).sum(-1).mean()
    if joints is not None and cfg.w_joints > 0:
        terms["joints"] = cfg.w_joints * ((out["joints"] - joints) ** 2).sum(-1).mean()
    terms["total"] = sum(terms.values())
    return terms


def deform(field, vertices, shape_code, pose_codes, chunk: int = 20000) -> np.ndarray:
    """Posed vertices (B, N, 3) of rest ``vertices`` (N, 3) for each pose code (B, latent)."""
    import torch

    pose_codes = np.asarray(pose_codes, np.float32).reshape(-1, field.prior.config.latent_dim)
    x = torch.as_tensor(np.asarray(vertices, np.float32))
    s = torch.as_tensor(np.asarray(shape_code, np.float32)).reshape(1, -1).expand(len(pose_codes), -1)
    m = torch.as_tensor(pose_codes)
    out = np.empty((len(pose_codes), len(x), 3), np.float32)
    with torch.no_grad():
        for a in range(0, len(x), chunk):
            xs = x[a:a + chunk][None].expand(len(m), -1, -1)
            out[:, a:a + chunk] = (xs + field(xs, s, m)["offsets"]).numpy()
    return out


def pmd(predicted, target) -> float:
    """Point-wise mesh distance x100 (design section 5): the mean Euclidean vertex distance on
    meshes already in the normalised frame of their rest mesh (height 1)."""
    return float(100 * np.linalg.norm(np.asarray(predicted) - np.asarray(target), axis=-1).mean())


def save_pose_field(path, field, info: dict):
    from zpt_lib.checkpoints import save_checkpoint

    return save_checkpoint(path, field.state_dict(), {"kind": "pose_field", "config": field.config.to_dict(), **info})


def load_pose_field(path):
    """Load a pose-field checkpoint (its prior decoder included): returns ``(field, info)``."""
    from zpt_lib.checkpoints import CheckpointError, load_state, read_info

    info = read_info(path)
    try:
        config = PoseFieldConfig(**info["config"])
    except (TypeError, KeyError) as err:
        raise CheckpointError(f"{path}: its config does not describe a pose field ({err})") from err
    field = build_pose_field(config)
    load_state(field, path)
    field.eval()
    return field, info

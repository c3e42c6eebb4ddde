"""The torch modules of the three networks: the shape decoder, the pose prior and the pose field M.

They are defined here, at module level, so that they import, pickle and name themselves in a
traceback like any class. This module imports torch when it is imported; the numpy-first modules
that describe each network (:mod:`zpt_lib.shape`, :mod:`zpt_lib.prior`, :mod:`zpt_lib.pose`: its
config, losses, training, fitting and checkpoints) import it inside the functions that build one,
so that reading a config or a mesh never waits for torch.
"""

from __future__ import annotations

import torch
from torch import nn

from zpt_lib.pose import PaperFieldConfig, PoseFieldConfig
from zpt_lib.prior import PriorConfig, rotmat_from_6d, rotmat_to_6d
from zpt_lib.shape import ShapeConfig, positional_encoding
from zpt_lib.skeleton import forward_kinematics


def mlp(sizes, first_activation: bool = False):
    """Linear layers of ``sizes`` with SiLU between them (and before the first, if asked)."""
    layers = [nn.SiLU()] if first_activation else []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.SiLU())
    return nn.Sequential(*layers)


class ShapeDecoder(nn.Module):
    """The shape decoder F, O, P, Q (:mod:`zpt_lib.shape`); the codes live outside it."""

    def __init__(self, cfg: ShapeConfig):
        super().__init__()
        self.config = cfg
        pe_dim = 3 * (1 + 2 * cfg.n_frequencies)
        self.first_x = nn.Linear(pe_dim, cfg.hidden)
        self.first_s = nn.Linear(cfg.code_dim, cfg.hidden, bias=False)
        self.F = mlp([cfg.hidden] * cfg.layers + [cfg.embed_dim], first_activation=True)
        half = cfg.hidden // 2
        self.O = mlp([cfg.embed_dim, half, 1], first_activation=True)
        self.P = mlp([cfg.embed_dim, half, cfg.n_parts], first_activation=True)
        self.Q = mlp([cfg.embed_dim + cfg.code_dim, half, 3], first_activation=True)

    def point_term(self, x):
        """The code-independent part of F's first layer, computed once per point set."""
        return self.first_x(positional_encoding(x, self.config.n_frequencies))

    def embed(self, x, s, point_term=None):
        """e = F([x, s]); x (B, N, 3), s (B, d); ``point_term`` may be precomputed."""
        h = (self.point_term(x) if point_term is None else point_term) + self.first_s(s)[:, None, :]
        return self.F(h)

    def forward(self, x, s, point_term=None):
        e = self.embed(x, s, point_term)
        s_n = s[:, None, :].expand(-1, e.shape[1], -1)
        return {"embedding": e, "occupancy": self.O(e)[..., 0], "parts": self.P(e),
                "inverse": self.Q(torch.cat([s_n, e], dim=-1))}


class PosePrior(nn.Module):
    """The pose prior, a VAE over local joint rotations (:mod:`zpt_lib.prior`)."""

    def __init__(self, cfg: PriorConfig):
        super().__init__()
        self.config = cfg
        n_in = 6 * len(cfg.active)
        h = cfg.hidden
        self.encoder = nn.Sequential(nn.Linear(n_in, h), nn.LeakyReLU(0.2), nn.Linear(h, h), nn.LeakyReLU(0.2))
        self.to_mean = nn.Linear(h, cfg.latent_dim)
        self.to_scale = nn.Linear(h, cfg.latent_dim)
        self.decoder = nn.Sequential(nn.Linear(cfg.latent_dim, h), nn.LeakyReLU(0.2), nn.Linear(h, h),
                                     nn.LeakyReLU(0.2), nn.Linear(h, n_in))
        self.register_buffer("active_index", torch.as_tensor(cfg.active, dtype=torch.long))
        self.register_buffer("mean_rest_joints", torch.as_tensor(cfg.mean_rest_joints, dtype=torch.float32))

    @property
    def n_joints(self) -> int:
        return len(self.config.joint_names)

    def encode(self, rotations):
        """Local rotations (B, J, 3, 3) -> the code's distribution (a torch Normal)."""
        x = rotmat_to_6d(rotations[:, self.active_index].float()).flatten(1)
        h = self.encoder(x)
        return torch.distributions.Normal(self.to_mean(h), nn.functional.softplus(self.to_scale(h)) + 1e-6)

    def decode(self, code):
        """Codes (B, latent) -> local rotations (B, J, 3, 3); fixed joints are the identity."""
        out = rotmat_from_6d(self.decoder(code).reshape(len(code), -1, 6))
        full = torch.eye(3, dtype=out.dtype, device=out.device).repeat(len(code), self.n_joints, 1, 1)
        return full.index_copy(1, self.active_index, out)

    def forward(self, rotations):
        q = self.encode(rotations)
        code = q.rsample()
        return self.decode(code), q


class PoseField(nn.Module):
    """M (:mod:`zpt_lib.pose`): skinning weights, joints and a residual from the shape module's point
    features. ``prior`` and ``shape_model``: trained modules whose weights are copied in (frozen);
    without them they are left untrained (to be loaded from a checkpoint)."""

    def __init__(self, cfg: PoseFieldConfig, prior=None, shape_model=None):
        super().__init__()
        self.config = cfg
        pcfg, scfg = PriorConfig(**cfg.prior), ShapeConfig(**cfg.shape)
        self.prior, self.shape = PosePrior(pcfg), ShapeDecoder(scfg)
        for frozen, trained in ((self.prior, prior), (self.shape, shape_model)):
            if trained is not None:
                frozen.load_state_dict(trained.state_dict())
            frozen.requires_grad_(False)
        self.parents = list(pcfg.parents)
        n_joints = len(pcfg.joint_names)
        feats = scfg.embed_dim + scfg.n_parts
        h = cfg.hidden
        self.W = mlp([feats] + [h] * cfg.weight_layers + [n_joints])
        self.A = mlp([feats, cfg.joint_hidden, cfg.joint_hidden, n_joints])
        self.R = mlp([feats + pcfg.latent_dim] + [h] * cfg.residual_layers + [3])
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

    def forward(self, x, s, m, joints=None, feats=None, params=None, weights=None):
        """x (B, N, 3) rest points, s (B, code), m (B, latent) -> a dict with ``offsets`` (B, N, 3),
        ``weights`` (B, N, J), ``joints`` (B, J, 3), ``rotations`` (B, J, 3, 3), ``residual``.
        ``joints``: precomputed from the whole character (see :func:`deform`); by default they
        are pooled over ``x`` itself. ``feats``: :meth:`features` of ``x``, when already known.
        ``params``: per-item copies of the W and R heads (see :meth:`head`). ``weights``: skin weights
        (B, N, J) to use instead of the W head's (a character's mixed with carried ones)."""
        feats = self.features(x, s) if feats is None else feats
        if joints is None:
            joints = self.joints(x, feats)
        skinned, weights, rotations = self.skin(x, feats, m, joints, params, weights)
        residual = self.residual(feats, m, params)
        return {"offsets": skinned - x + residual, "weights": weights, "joints": joints,
                "rotations": rotations, "residual": residual}


class PaperPoseField(nn.Module):
    """The paper's M (:class:`zpt_lib.pose.PaperFieldConfig`): a plain MLP on ``[x, s, m]``. Its
    first layer is split into a point part and a code part (the same linear map as one layer on
    the concatenation, without repeating the codes for every point)."""

    def __init__(self, cfg: PaperFieldConfig):
        super().__init__()
        self.config = cfg
        self.first_x = nn.Linear(3, cfg.hidden)
        self.first_codes = nn.Linear(cfg.code_dim + cfg.latent_dim, cfg.hidden, bias=False)
        self.rest = mlp([cfg.hidden] * cfg.layers + [3], first_activation=True)

    def forward(self, x, s, m):
        """x (B, N, 3) rest points, s (B, code), m (B, latent) -> ``{"offsets": (B, N, 3)}``."""
        h = self.first_x(x) + self.first_codes(torch.cat([s, m], dim=-1))[:, None, :]
        return {"offsets": self.rest(h)}


class ShapeCheckpoint(nn.Module):
    """What a shape checkpoint holds: the decoder and the training characters' codes."""

    def __init__(self, decoder: ShapeDecoder, n_codes: int):
        super().__init__()
        self.decoder = decoder
        self.register_buffer("codes", torch.zeros(n_codes, decoder.config.code_dim))

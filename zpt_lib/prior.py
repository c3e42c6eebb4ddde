"""A VPoser-style pose prior (design section 2): a VAE over the body skeleton's joint rotations.

The paper takes its pose code from VPoser (32-D). VPoser and AMASS cannot be shipped, so we train
our own on the project's pose library (procedural motions and random poses within joint limits):

* encoder: the 6-D rotation (first two matrix columns) of every *moving* joint -> two 512-wide
  layers -> a mean and a softplus scale of a 32-D Gaussian;
* decoder: 32-D code -> two 512-wide layers -> a 6-D rotation per moving joint, turned into a
  rotation matrix by Gram-Schmidt. Joints that never move (their limits are all zero, such as
  ``LHipJoint``) decode to the identity exactly.

Loss: rotation-matrix reconstruction + joint positions through forward kinematics on the mean
body + KL to N(0, I) (weight about 0.005, as VPoser). The code of a pose is the encoder mean; a
code drawn from N(0, I) decodes to a plausible pose.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class PriorConfig:
    """The skeleton the prior speaks about and the network sizes."""

    joint_names: list
    parents: list
    #: indices of the joints that move (the others are always the identity)
    active: list
    #: rest joints (J, 3) of the mean training body, normalised frame: for the position loss and fits
    mean_rest_joints: list
    latent_dim: int = 32
    hidden: int = 512
    w_kl: float = 5e-3
    w_joints: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class PriorTrainConfig:
    steps: int = 8000
    batch: int = 256
    lr: float = 1e-3
    final_lr_share: float = 0.05
    seed: int = 0
    log_every: int = 50


def rotmat_to_6d(R):
    """(..., 3, 3) -> (..., 6): the first two columns (Zhou et al.'s continuous representation)."""
    return R[..., :, :2].transpose(-1, -2).reshape(*R.shape[:-2], 6)


def rotmat_from_6d(d6):
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt: columns a, b orthonormalised, c = a x b."""
    import torch

    a, b = d6[..., :3], d6[..., 3:]
    a = torch.nn.functional.normalize(a, dim=-1)
    b = torch.nn.functional.normalize(b - (a * b).sum(-1, keepdim=True) * a, dim=-1)
    return torch.stack([a, b, torch.cross(a, b, dim=-1)], dim=-1)


def build_prior(config: PriorConfig):
    """The prior as a torch module (:class:`zpt_lib.nets.PosePrior`), untrained."""
    from zpt_lib.nets import PosePrior

    return PosePrior(config)


# ---------------------------------------------------------------------------------------------
# Training and its loss
# ---------------------------------------------------------------------------------------------

def joint_positions(prior, rotations, rest_joints=None):
    """Joint positions (B, J, 3) of ``rotations`` on ``rest_joints`` (default: the mean body)."""
    from zpt_lib.skeleton import forward_kinematics

    rest = prior.mean_rest_joints if rest_joints is None else rest_joints
    pos, _ = forward_kinematics(rotations, rest, prior.config.parents)
    return pos


def prior_loss(prior, rotations) -> dict:
    """Reconstruction (rotations and joint positions, both squared) + weighted KL."""
    import torch

    decoded, q = prior(rotations)
    cfg = prior.config
    terms = {"rotation": ((decoded - rotations) ** 2).sum((-1, -2)).mean()}
    if cfg.w_joints > 0:
        terms["joints"] = cfg.w_joints * 100 * ((joint_positions(prior, decoded) -
                                                  joint_positions(prior, rotations)) ** 2).sum(-1).mean()
    p = torch.distributions.Normal(torch.zeros_like(q.loc), torch.ones_like(q.scale))
    terms["kl"] = cfg.w_kl * torch.distributions.kl_divergence(q, p).sum(-1).mean()
    terms["total"] = sum(terms.values())
    return terms


def train_prior(rotations: np.ndarray, config: PriorConfig, train: PriorTrainConfig = PriorTrainConfig(),
                progress: bool = True) -> tuple:
    """Train a prior on local rotations (P, J, 3, 3); returns ``(prior, record)``."""
    import torch

    from zpt_lib.training import new_record, train_loop

    torch.manual_seed(train.seed)
    rng = np.random.default_rng(train.seed)
    prior = build_prior(config)
    data = torch.as_tensor(rotations, dtype=torch.float32)
    opt = torch.optim.Adam(prior.parameters(), lr=train.lr)
    record = train_loop(opt, train, lambda step: prior_loss(prior, data[rng.integers(len(data), size=train.batch)]),
                        new_record(), "pose prior", progress)
    prior.eval()
    return prior, record


# ---------------------------------------------------------------------------------------------
# Using a prior
# ---------------------------------------------------------------------------------------------

def encode(prior, rotations) -> np.ndarray:
    """The codes (B, latent) of local rotations (B, J, 3, 3): the encoder means."""
    import torch

    with torch.no_grad():
        return prior.encode(torch.as_tensor(np.asarray(rotations), dtype=torch.float32)).loc.numpy()


def decode(prior, codes) -> np.ndarray:
    """Local rotations (B, J, 3, 3) of codes (B, latent)."""
    import torch

    with torch.no_grad():
        return prior.decode(torch.as_tensor(np.asarray(codes), dtype=torch.float32).reshape(-1, prior.config.latent_dim)).numpy()


def sample(prior, n: int, seed: int = 0, temperature: float = 1.0) -> np.ndarray:
    """``n`` codes drawn from N(0, temperature^2 I) (seeded)."""
    rng = np.random.default_rng(seed)
    return (temperature * rng.standard_normal((n, prior.config.latent_dim))).astype(np.float32)


def interpolate(code_a, code_b, n: int) -> np.ndarray:
    """``n`` codes on the straight line from ``code_a`` to ``code_b`` (both ends included)."""
    t = np.linspace(0.0, 1.0, n, dtype=np.float32)[:, None]
    return (1 - t) * np.asarray(code_a, np.float32)[None] + t * np.asarray(code_b, np.float32)[None]


def geodesic_degrees(R_a, R_b) -> np.ndarray:
    """The angle (degrees) of the rotation between R_a and R_b, elementwise over (..., 3, 3)."""
    R_a, R_b = np.asarray(R_a, np.float64), np.asarray(R_b, np.float64)
    trace = np.einsum("...ij,...ij->...", R_a, R_b)
    return np.degrees(np.arccos(np.clip((trace - 1) / 2, -1.0, 1.0)))


def reconstruction_error(prior, rotations) -> dict:
    """How well encode -> decode returns poses (P, J, 3, 3): the mean angle error over the moving
    joints (degrees) and the mean joint position error on the mean body (x100, height-1 body)."""
    import torch

    decoded = decode(prior, encode(prior, rotations))
    active = prior.config.active
    angles = geodesic_degrees(decoded[:, active], np.asarray(rotations)[:, active])
    with torch.no_grad():
        pa = joint_positions(prior, torch.as_tensor(decoded)).numpy()
        pb = joint_positions(prior, torch.as_tensor(np.asarray(rotations), dtype=torch.float32)).numpy()
    return {"mean_angle_deg": float(angles.mean()), "max_angle_deg": float(angles.max()),
            "mean_joint_error_x100": float(100 * np.linalg.norm(pa - pb, axis=-1).mean())}


def save_prior(path, prior, info: dict):
    from zpt_lib.checkpoints import save_checkpoint

    return save_checkpoint(path, prior.state_dict(), {"kind": "pose_prior", "config": prior.config.to_dict(), **info})


def load_prior(path):
    """Load a prior checkpoint: returns ``(prior, info)``."""
    from zpt_lib.checkpoints import load_state, read_config

    config, info = read_config(path, PriorConfig, "a pose prior")
    prior = build_prior(config)
    load_state(prior, path)
    prior.eval()
    return prior, info

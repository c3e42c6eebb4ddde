"""Backward passes lifted out of the subnormal range give the gradient autograd gives."""

import torch

from zpt_lib.gradients import scaled_backward


def _mean_bce_of_a_small_mlp(code, saturated: bool):
    gen = torch.Generator().manual_seed(0)
    weight, x = (t.to(code.dtype) for t in (torch.randn(8, generator=gen), torch.randn(4000, 8, generator=gen)))
    logit = torch.tanh(x + code) @ weight * (120.0 if saturated else 1.0)
    target = (logit.detach() > 0).float()  # every point fitted: a saturated logit's gradient is about e^-120
    return torch.nn.functional.binary_cross_entropy_with_logits(logit, target)


def test_scaled_backward_gives_autograds_gradient():
    torch.manual_seed(0)
    plain = torch.randn(8, requires_grad=True)
    scaled = plain.detach().clone().requires_grad_(True)
    _mean_bce_of_a_small_mlp(plain, saturated=False).backward()
    scaled_backward(_mean_bce_of_a_small_mlp(scaled, saturated=False), [scaled])
    assert torch.equal(plain.grad, scaled.grad)  # a power of two scales floats exactly


def test_scaled_backward_keeps_what_plain_backward_loses_to_underflow():
    """Every point fitted, logits up to +-120 or so: the points' gradients are subnormal floats, which
    keep fewer digits the smaller they are; the scaled pass keeps them all until the final sum."""
    torch.manual_seed(0)
    start = torch.randn(8)
    plain, scaled, exact = (start.clone().to(dtype).requires_grad_(True)
                            for dtype in (torch.float32, torch.float32, torch.float64))
    _mean_bce_of_a_small_mlp(plain, saturated=True).backward()
    scaled_backward(_mean_bce_of_a_small_mlp(scaled, saturated=True), [scaled])
    _mean_bce_of_a_small_mlp(exact, saturated=True).backward()
    error = lambda grad: float(((grad.double() - exact.grad).abs() / exact.grad.abs()).max())  # noqa: E731
    assert error(scaled.grad) < 1e-4 and error(scaled.grad) < error(plain.grad)


def test_scaled_backward_spares_a_cold_start_the_sympy_import():
    """A backward pass given an incoming gradient runs torch's shape check, which imports sympy
    (about 0.3 s of a 4 s cold ``zpt transfer``); the scaled loss gives the same gradient without it."""
    import subprocess
    import sys

    script = ("import sys, torch\nfrom zpt_lib.gradients import scaled_backward\n"
              "x = torch.ones(3, requires_grad=True)\nscaled_backward((x ** 2).sum(), [x])\n"
              "assert x.grad.tolist() == [2.0, 2.0, 2.0]\nprint('sympy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

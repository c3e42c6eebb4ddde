"""Backward passes that stay fast on the CPU: gradients lifted away from the subnormal range.

The losses here are means over thousands of points, and many points are already fitted (an
occupancy logit of -80 has a gradient of about e^-80 / N): their gradients are tiny, down into
subnormal floats (below 1.2e-38), and x86 arithmetic on those is slow. Flushing subnormals to
zero does not reach the math library's worker threads. Scaling the backward pass by a power of
two does: backward is linear in the incoming gradient and a power of two multiplies floats
exactly, so the gradient is the same number, only its smallest contributions are no longer lost
to underflow. Measured (``benchmarks/subnormals.py``): one of the shape fit's backward products
1.2 x faster, the fit's L-BFGS polish 3% and one pose's test-time training 8% faster, with
bit-identical results on that character.
"""

from __future__ import annotations

#: 2^24: lifts gradients as small as 1e-45 above the subnormal range; the largest gradient of a
#: mean loss here (about 1) stays far below float32's limit (3e38).
SCALE = 2.0 ** 24


def scaled_backward(loss, tensors) -> None:
    """``loss.backward()``, computed at ``SCALE`` times the loss and divided back, for the
    leaf ``tensors`` whose ``.grad`` the caller reads (their gradients must be zero before)."""
    # The loss scaled, not an incoming gradient given: the gradient reaching ``loss`` is SCALE
    # either way, exactly, but given one, torch's shape check imports sympy (0.3 s of a cold start).
    (loss * SCALE).backward()
    for tensor in tensors:
        if tensor.grad is not None:
            tensor.grad.mul_(1.0 / SCALE)

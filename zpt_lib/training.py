"""The one training loop the three models share (shape decoder, pose prior, pose field).

Each model's training code (:func:`zpt_lib.train.train_shape`, :func:`zpt_lib.prior.train_prior`,
:func:`zpt_lib.train.train_pose`) builds its model, optimiser and data, and hands this loop a
function that returns the loss terms of one step; the loop does what all three need alike:

* the learning-rate schedule (a cosine from ``cfg.lr`` down to ``cfg.lr * cfg.final_lr_share``);
* one optimiser step per call;
* logging: a running average of every term (0.9 / 0.1), recorded every ``cfg.log_every`` steps
  and at the last one, shown on a progress bar;
* resuming: the loop starts after the last step in ``record`` and, every ``cfg.checkpoint_every``
  steps, hands control to ``checkpoint`` to save what the model needs to go on, the record with
  its running averages included (so a resumed run logs exactly what an unbroken one would);
* the clock: ``record["seconds"]`` counts training time only, not the time ``after_step`` spends
  (an evaluation, say), and carries over a resume.

Only numpy is imported here; torch comes with the model and the optimiser handed in.
"""

from __future__ import annotations

import time

import numpy as np


def cosine_lr_share(cfg, step: int) -> float:
    """The share of ``cfg.lr`` at ``step``: a cosine from 1 down to ``cfg.final_lr_share``."""
    return cfg.final_lr_share + (1 - cfg.final_lr_share) * 0.5 * (1 + np.cos(np.pi * step / cfg.steps))


def new_record(**extra) -> dict:
    """An empty training record: steps logged, the running losses at them, training seconds."""
    return {"steps": [], "losses": [], "seconds": 0.0, **extra}


def train_loop(opt, cfg, loss_at, record: dict, desc: str, progress: bool = True, checkpoint=None,
               after_step=None) -> dict:
    """Run ``cfg.steps`` optimiser steps (``cfg``: ``steps``, ``lr``, ``final_lr_share``,
    ``log_every`` and, with ``checkpoint``, ``checkpoint_every``), starting after the last step
    ``record`` holds. ``loss_at(step)`` returns the step's loss terms, a dict of torch scalars
    with their sum under ``"total"``; ``after_step(step, seconds)`` runs after each step (an
    evaluation), its time not counted; ``checkpoint(step)`` runs every ``cfg.checkpoint_every``
    steps but not after the last one, with ``record["seconds"]`` up to date. Returns ``record``."""
    from tqdm.auto import tqdm

    start = record["steps"][-1] + 1 if record["steps"] else 0
    clock = time.perf_counter() - record["seconds"]  # training time so far = now - clock
    running = record.pop("running", None)  # a resumed run goes on averaging where it stopped
    bar = tqdm(range(start, cfg.steps), desc=desc, disable=not progress, initial=start, total=cfg.steps)
    for step in bar:
        for group in opt.param_groups:
            group["lr"] = cfg.lr * cosine_lr_share(cfg, step)
        terms = loss_at(step)
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
        values = {k: float(v.detach()) for k, v in terms.items()}
        # a term missing from one step (no labelled character drawn) keeps its average
        running = values if running is None else {k: 0.9 * running.get(k, v) + 0.1 * v for k, v in values.items()}
        if step % cfg.log_every == 0 or step == cfg.steps - 1:
            record["steps"].append(step)
            record["losses"].append(running)
            bar.set_postfix(loss=f"{running['total']:.3g}")
        if after_step is not None:
            paused = time.perf_counter()
            after_step(step, paused - clock)
            clock += time.perf_counter() - paused
        if checkpoint is not None and (step + 1) % cfg.checkpoint_every == 0 and step + 1 < cfg.steps:
            record["seconds"], record["running"] = time.perf_counter() - clock, running
            checkpoint(step)
            del record["running"]
    bar.close()
    record["seconds"] = time.perf_counter() - clock
    return record

"""Run by tests/test_pose.py under ``torchrun --nproc_per_node 2``: a few DDP steps of the pose
field on a tiny pickled dataset; each process saves its final weights."""

import pickle
import sys
from pathlib import Path

import torch


def main(folder: str):
    import torch.distributed as dist

    from zpt_lib.prior import load_prior
    from zpt_lib.shape import ShapeConfig, build_model
    from zpt_lib.train import train_pose

    torch.set_num_threads(1)
    folder = Path(folder)
    with open(folder / "data.pkl", "rb") as fh:
        data, shape_state, field_config, cfg = pickle.load(fh)
    prior, _ = load_prior(folder / "prior.pt")
    shape_model = build_model(ShapeConfig(**field_config.shape))
    shape_model.load_state_dict(shape_state)
    record = train_pose(data, prior, shape_model, field_config, cfg, progress=False)
    rank = dist.get_rank()
    torch.save(record["field"].state_dict(), folder / f"rank{rank}.pt")
    torch.save(record["losses"], folder / f"losses{rank}.pt")
    dist.destroy_process_group()


if __name__ == "__main__":
    main(sys.argv[1])

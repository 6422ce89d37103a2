"""Train the cable segmentation network: ``python -m craft_ui.annotate.learned.train``.

Renders ``--images`` randomised training images of the static boards (:mod:`.data`, seeds
from ``TRAIN_SEED_BASE``; ``--workers`` processes), then trains :class:`.model.CableNet`
on random crops (two in three centred on the cable), flipped and turned by quarter turns,
with a soft-label binary cross-entropy plus a Dice term, Adam and a cosine learning rate.
An epoch is ``CROPS_PER_IMAGE`` crops per image. The defaults reproduce the shipped
weights (seed, image count, epochs and the rest are stored in the file's metadata).
"""

# torch is the optional `learned` extra: type-checked where it is installed, not an error where not.
# pyright: reportMissingImports=false

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

CROPS_PER_IMAGE = 8
CROP_PX = 80


def _render_share(
    args: tuple[list[str], int, int, int, float, float],
) -> list[tuple[np.ndarray, np.ndarray]]:
    from craft_ui.annotate.learned.data import make_samples
    from craft_ui.board import load_board

    names, n, seed, worker, near_share, taut_share = args
    boards = [load_board(b) for b in names]
    samples = make_samples(boards, n, seed * 1000 + worker, worker == 0, near_share, taut_share)
    return [(s.image_rgb, s.label) for s in samples]


def render_dataset(
    boards: Sequence[str],
    n_images: int,
    seed: int,
    workers: int,
    near_share: float = 0.0,
    taut_share: float = 0.0,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The training images, rendered in ``workers`` processes (deterministic per seed and
    number of processes: process ``i`` draws its share as
    :func:`~craft_ui.annotate.learned.data.make_samples` does at seed ``seed · 1000 + i``)."""
    shares = [n_images // workers + (1 if i < n_images % workers else 0) for i in range(workers)]
    jobs = [(list(boards), n, seed, i, near_share, taut_share) for i, n in enumerate(shares)]
    if workers == 1:
        return _render_share(jobs[0])
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        parts = pool.map(_render_share, jobs)
    return [s for part in parts for s in part]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m craft_ui.annotate.learned.train",
        description=(__doc__ or "").split("\n\n")[0],
    )
    p.add_argument("--images", type=int, default=400, help="training images to render")
    p.add_argument("--epochs", type=float, default=12.0)
    p.add_argument("--batch", type=int, default=12)
    p.add_argument("--lr", type=float, default=3e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--widths", default="8,16,24", help="channels at the three scales")
    p.add_argument(
        "--near-touching",
        type=float,
        default=0.2,
        metavar="SHARE",
        help="share of the images whose cable's tail runs back alongside itself 1-4 mm away",
    )
    p.add_argument(
        "--taut",
        type=float,
        default=0.25,
        metavar="SHARE",
        help="share of the images whose cable lies in straight stretches, as one pulled taut "
        "between fixtures",
    )
    p.add_argument("--workers", type=int, default=2, help="processes that render the images")
    p.add_argument("--threads", type=int, default=2, help="torch threads")
    p.add_argument("-o", "--output", default=None, help="weights file (default: the shipped one)")
    p.add_argument(
        "--cache",
        default=None,
        metavar="NPZ",
        help="keep the rendered images in this file and reuse them when it exists",
    )
    p.add_argument(
        "--stop-after",
        type=int,
        default=None,
        metavar="STEPS",
        help="stop after this many steps of the schedule (the weights record it)",
    )
    p.add_argument(
        "--board", action="append", default=[], help="board (repeatable; default: static boards)"
    )
    args = p.parse_args(argv)

    import torch
    from torch.nn import functional as F

    from craft_ui.annotate.learned import WEIGHTS_FILE
    from craft_ui.annotate.learned.model import CableNet, normalise
    from craft_ui.board import static_board_names

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    boards = args.board or static_board_names()
    out = Path(args.output) if args.output else Path(__file__).with_name(WEIGHTS_FILE)

    t0 = time.perf_counter()
    cache = Path(args.cache) if args.cache else None
    if cache is not None and cache.is_file():
        with np.load(cache) as z:
            n = int(z["n"])
            data = [(z[f"image{i}"], z[f"label{i}"]) for i in range(n)]
        print(f"loaded {len(data)} rendered images from {cache}", flush=True)
    else:
        data = render_dataset(
            boards, args.images, args.seed, max(1, args.workers), args.near_touching, args.taut
        )
        if cache is not None:
            arrays = {f"image{i}": im for i, (im, _) in enumerate(data)}
            arrays.update({f"label{i}": lb for i, (_, lb) in enumerate(data)})
            np.savez(cache, n=np.array(len(data)), **arrays)  # pyright: ignore[reportArgumentType]
    t_render = time.perf_counter() - t0
    print(f"rendered {len(data)} images in {t_render:.0f} s", flush=True)
    pad = CROP_PX // 2
    images = [np.pad(im, ((pad, pad), (pad, pad), (0, 0)), mode="reflect") for im, _ in data]
    labels = [np.pad(lb, ((pad, pad), (pad, pad))) for _, lb in data]

    widths = tuple(int(w) for w in args.widths.split(","))
    net = CableNet(widths)
    steps = max(1, math.ceil(args.epochs * len(data) * CROPS_PER_IMAGE / args.batch))
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    sched = torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=args.lr, total_steps=steps, pct_start=0.1
    )
    from craft_ui.annotate.learned.data import crop_centres

    t1 = time.perf_counter()
    net.train()
    running = 0.0
    last = min(steps, args.stop_after) if args.stop_after else steps

    def save(done: int) -> None:
        meta = {
            "seed": args.seed,
            "images": len(data),
            "near_touching": float(args.near_touching),
            "taut": float(args.taut),
            # Each rendering process draws its own samples (at seed · 1000 + process): the
            # images, and so the weights, depend on how many processes rendered them.
            "workers": max(1, args.workers),
            "epochs": float(args.epochs),
            "steps": steps,
            "steps_run": done,
            "batch": args.batch,
            "crop_px": CROP_PX,
            "lr": float(args.lr),
            "widths": list(widths),
            "boards": list(boards),
            "render_s": round(t_render, 1),
            "train_s": round(time.perf_counter() - t1, 1),
            "threads": args.threads,
            "final_loss": round(running, 5),
            "torch": str(torch.__version__),
        }
        state = {k: v.detach().clone() for k, v in net.state_dict().items()}
        was_training = net.training
        torch.save({"meta": meta, "state_dict": state}, out)
        net.train(was_training)
        print(f"wrote {out} ({os.path.getsize(out) / 1e6:.3f} MB): {meta}", flush=True)

    for step in range(last):
        xs, ys = [], []
        for _ in range(args.batch):
            i = int(rng.integers(len(data)))
            (cx, cy) = crop_centres(data[i][1], rng, 1)[0]
            x = images[i][cy : cy + CROP_PX, cx : cx + CROP_PX]
            y = labels[i][cy : cy + CROP_PX, cx : cx + CROP_PX]
            k = int(rng.integers(4))
            x, y = np.rot90(x, k), np.rot90(y, k)
            if rng.random() < 0.5:
                x, y = x[:, ::-1], y[:, ::-1]
            # Exposure and white balance of another camera.
            gain = rng.uniform(0.75, 1.25) * rng.uniform(0.9, 1.1, 3)
            xf = np.clip(x * gain + rng.uniform(-20, 20), 0, 255).astype(np.float32)
            xs.append(np.ascontiguousarray(xf.transpose(2, 0, 1)))
            ys.append(np.ascontiguousarray(y, dtype=np.float32)[None] / 255.0)
        xb = normalise(torch.from_numpy(np.stack(xs)))
        yb = torch.from_numpy(np.stack(ys))
        logits = net(xb)
        bce = F.binary_cross_entropy_with_logits(
            logits, yb, pos_weight=torch.tensor(2.0, dtype=torch.float32)
        )
        prob = torch.sigmoid(logits)
        dice = 1.0 - (2.0 * (prob * yb).sum() + 1.0) / (prob.sum() + yb.sum() + 1.0)
        loss = bce + 0.5 * dice
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        running = 0.98 * running + 0.02 * float(loss.detach()) if step else float(loss.detach())
        if step % 50 == 0 or step == last - 1:
            el = time.perf_counter() - t1
            print(
                f"step {step + 1}/{steps}  loss {running:.4f}  {el:.0f} s "
                f"(~{el / (step + 1) * (last - step - 1):.0f} s left)",
                flush=True,
            )
        if (step + 1) % 100 == 0 and step + 1 < last:
            save(step + 1)  # a usable file even if the run is cut short
    net.eval()
    save(last)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Offline training of the NN predictor (Sec. 6.2: 10,000 samples, 50 epochs), pure torch.

Data come in as arrays (the twin makes them, see ``twin/training.py``); this module never sees
the simulator. The split is chronological: the last ``test_fraction`` of the samples are held
out, so the test error is on motion the networks never saw.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from controllers.nn_predictor import CranePredictor, NarxNet, Scales, training_pairs


def _fit_net(net: NarxNet, x: np.ndarray, target: np.ndarray, epochs: int, lr: float,
             batch: int, seed: int, progress: Callable[[str, int, int, float], None] | None,
             label: str) -> list[float]:
    gen = torch.Generator().manual_seed(seed)
    xt = torch.as_tensor(x, dtype=torch.float64)
    yt = torch.as_tensor(target, dtype=torch.float64)
    net.double().train()
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs)
    losses = []
    for epoch in range(epochs):
        perm = torch.randperm(len(xt), generator=gen)
        total = 0.0
        for i in range(0, len(xt), batch):
            idx = perm[i:i + batch]
            opt.zero_grad()
            loss = torch.mean((net(xt[idx]) - yt[idx]) ** 2)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        sched.step()
        losses.append(total / len(xt))
        if progress is not None:
            progress(label, epoch + 1, epochs, losses[-1])
    net.eval()
    return losses


def train_predictor(
    u: np.ndarray, theta: np.ndarray, speed: np.ndarray, episode_starts: np.ndarray,
    plant: dict[str, float], *, epochs: int = 50, lr: float = 3e-3, batch: int = 64,
    test_fraction: float = 0.2, seed: int = 0,
    progress: Callable[[str, int, int, float], None] | None = None,
) -> tuple[CranePredictor, dict]:
    """Fit both NARX nets; returns the predictor and a report of train/test errors.

    The report gives, on the held-out samples, the one-step mean squared error of each model
    in physical units and that of the zero-order-hold baseline y(t+1) = y(t).
    """
    torch.set_num_threads(1)  # tiny nets: one thread is faster and bit-reproducible
    n = len(u)
    split = int(round(n * (1 - test_fraction)))
    starts = episode_starts.copy()
    starts[split] = True  # no history across the split
    scales = Scales(
        force=float(plant["f_x_max"]),
        angle=float(max(np.abs(theta).max(), 1e-3)),
        speed=float(max(np.abs(speed).max(), 1e-3)),
        d_angle=float(max(np.abs(np.diff(theta)).max(), 1e-9)),
        d_speed=float(max(np.abs(np.diff(speed)).max(), 1e-9)),
    )
    pred = CranePredictor(scales, plant, seed=seed)
    report: dict = {"samples": int(n), "train_samples": int(split), "test_samples": int(n - split),
                    "epochs": epochs, "lr": lr, "batch": batch, "seed": seed, "models": {}}
    for label, y, net, y_scale, d_scale in (
        ("angle", theta, pred.angle_net, scales.angle, scales.d_angle),
        ("speed", speed, pred.speed_net, scales.speed, scales.d_speed),
    ):
        u_h, y_h, y_next, t_row = training_pairs(u, y, starts)
        train = t_row + 1 < split
        x = pred.features(u_h, y_h, y_scale)
        target = (y_next - y_h[:, 0]) / d_scale
        losses = _fit_net(net, x[train], target[train], epochs, lr, batch, seed, progress, label)
        with torch.no_grad():
            step = net(torch.as_tensor(x[~train], dtype=torch.float64)).numpy() * d_scale
        err = y_h[~train, 0] + step - y_next[~train]
        zoh = y_h[~train, 0] - y_next[~train]
        report["models"][label] = {
            "train_loss_normalised": losses[-1],
            "test_mse": float(np.mean(err**2)),
            "test_rmse": float(np.sqrt(np.mean(err**2))),
            "zoh_baseline_mse": float(np.mean(zoh**2)),
            "improvement_over_zoh": float(np.mean(zoh**2) / max(np.mean(err**2), 1e-300)),
            "units": "rad" if label == "angle" else "m/s",
            "rows": int(len(t_row)),
        }
    pred.training = {k: v for k, v in report.items() if k != "models"}
    pred.training["test"] = {k: {"test_mse": v["test_mse"], "zoh_baseline_mse": v["zoh_baseline_mse"]}
                             for k, v in report["models"].items()}
    for net in (pred.angle_net, pred.speed_net):
        net.double().eval()
    return pred, report


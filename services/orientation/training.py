"""Training the biternion network on synthetic depth crops (von Mises loss, AdamW, one-cycle).

The checkpoint kept is the epoch with the lowest synthetic validation MAE (never chosen on real
data). Augmentation: horizontal flips, which mirror the orientation (phi -> -phi in the NICR
convention: facing image-right becomes facing image-left).

``Recipe.ema`` > 0 keeps an exponential moving average of the weights (and batch-norm statistics)
with that decay; the averaged weights are what is validated each epoch and kept. Averaging damps
the epoch-to-epoch swings (front/back flips come and go between epochs) at no inference cost.
"""

from __future__ import annotations

import copy
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from services.orientation.metrics import orientation_scores
from services.orientation.network import BiternionNet, angle, biternion, von_mises_loss
from services.orientation.preprocess import net_input


@dataclass
class Recipe:
    epochs: int = 16
    batch: int = 128
    lr: float = 3e-3
    weight_decay: float = 1e-4
    kappa: float = 1.0
    seed: int = 0
    width: int = 16
    hidden: int = 128
    ema: float = 0.0


@dataclass
class TrainResult:
    model: BiternionNet
    best_epoch: int
    history: list[dict] = field(default_factory=list)
    seconds: float = 0.0


def progress_bar(prefix: str, done: int, total: int, suffix: str = "", stream=sys.stderr) -> None:
    width = 30
    filled = int(width * done / max(total, 1))
    stream.write(f"\r{prefix} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} {suffix}   ")
    if done >= total:
        stream.write("\n")
    stream.flush()


def predict_angles(model: BiternionNet, crops_mm: np.ndarray, batch: int = 512, flip_tta: bool = False) -> np.ndarray:
    """Ray-relative angles (n,) radians for uint16 crops (n, H, W)."""
    model.eval()
    out = []
    with torch.no_grad():
        for s in range(0, len(crops_mm), batch):
            x = torch.from_numpy(net_input(crops_mm[s : s + batch]))
            b = model(x)
            if flip_tta:
                bf = model(torch.flip(x, dims=[3]))
                b = b + bf * torch.tensor([1.0, -1.0])  # mirror back: phi -> -phi
            out.append(angle(b).numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


@torch.no_grad()
def _ema_update(ema: BiternionNet, model: BiternionNet, decay: float) -> None:
    """ema <- decay * ema + (1 - decay) * model, for weights and batch-norm running statistics."""
    for e, m in zip(ema.state_dict().values(), model.state_dict().values()):
        if e.is_floating_point():
            e.mul_(decay).add_(m, alpha=1.0 - decay)
        else:
            e.copy_(m)


def train_network(
    train_crops: np.ndarray,
    train_labels: np.ndarray,
    val_crops: np.ndarray,
    val_labels: np.ndarray,
    recipe: Recipe,
    log: Callable[[str], None] = print,
    show_progress: bool = True,
) -> TrainResult:
    torch.manual_seed(recipe.seed)
    rng = np.random.default_rng(recipe.seed)
    model = BiternionNet(width=recipe.width, hidden=recipe.hidden)
    opt = torch.optim.AdamW(model.parameters(), lr=recipe.lr, weight_decay=recipe.weight_decay)
    steps_per_epoch = max(1, int(np.ceil(len(train_crops) / recipe.batch)))
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=recipe.lr, total_steps=recipe.epochs * steps_per_epoch)
    best: tuple[float, int, dict[str, torch.Tensor] | None] = (float("inf"), -1, None)  # (val MAE, epoch, weights)
    history = []
    ema = copy.deepcopy(model) if recipe.ema > 0 else None
    updates = 0
    t0 = time.perf_counter()
    for epoch in range(1, recipe.epochs + 1):
        model.train()
        order = rng.permutation(len(train_crops))
        total = 0.0
        for step in range(steps_per_epoch):
            idx = np.sort(order[step * recipe.batch : (step + 1) * recipe.batch])
            x = net_input(train_crops[idx])
            y = train_labels[idx].astype(np.float32).copy()
            flip = rng.random(len(idx)) < 0.5
            x[flip] = x[flip][..., ::-1]
            y[flip] = -y[flip]
            pred = model(torch.from_numpy(np.ascontiguousarray(x)))
            loss = von_mises_loss(pred, biternion(torch.from_numpy(y)), recipe.kappa)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            if ema is not None:
                updates += 1
                _ema_update(ema, model, min(recipe.ema, (1.0 + updates) / (10.0 + updates)))
            total += float(loss.detach()) * len(idx)
            if show_progress and (step % 10 == 0 or step == steps_per_epoch - 1):
                progress_bar(f"epoch {epoch}/{recipe.epochs}", step + 1, steps_per_epoch, f"loss {float(loss.detach()):.4f}")
        judged = model if ema is None else ema
        val = orientation_scores(predict_angles(judged, val_crops), val_labels)
        entry = {
            "epoch": epoch,
            "train_loss": round(total / len(train_crops), 5),
            **{f"val_{k}": v for k, v in val.items()},
            "seconds": round(time.perf_counter() - t0, 1),
        }
        history.append(entry)
        log(
            f"epoch {epoch}: loss {entry['train_loss']:.4f}  val MAE {val['mae_deg']} median {val['median_deg']} "
            f"flips {val['flips']}  ({entry['seconds']} s)"
        )
        if val["mae_deg"] is not None and val["mae_deg"] < best[0]:
            best = (val["mae_deg"], epoch, copy.deepcopy(judged.state_dict()))
    if best[2] is not None:
        model.load_state_dict(best[2])
    model.eval()
    return TrainResult(model, best[1], history, time.perf_counter() - t0)

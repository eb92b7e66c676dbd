"""Named GROWL configurations: ``paper`` (the paper's text, made leakage-free) and ``best`` (ours).

Every ``best`` improvement is one field, so an ablation is ``replace(BEST, field=paper_value)``
(``ablations()`` lists them, each with the row label used in docs/RESULTS.md).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

LOSSES = ("bce", "balanced", "positives")
CHECKPOINT_CRITERIA = ("f1", "loss")


@dataclass(frozen=True)
class GrowlConfig:
    """Everything that defines how a GROWL model is built and trained.

    Attributes:
        encoding: node input, ``raw`` (x, y, theta), ``raw-noori`` (x, y) or ``invariant``
            (egocentric pair geometry in the messages, see ``features``).
        decoder_pairs: feed the decoder the pair features (distance, bearings, effort angle).
        symmetric: symmetric decoder (mean of both orders).
        loss: ``bce`` (mean BCE over positives and all negatives, the paper's negative injection),
            ``balanced`` (positives and negatives weighted equally), ``positives`` (no negatives:
            the paper's ``edg`` ablation).
        threshold: link threshold; ``None`` chooses it on validation frames.
        grouping: ``components`` (paper) or ``average`` (average linkage, no bridge chaining).
        augment: random rotation/translation/reflection/scale/orientation jitter of training scenes.
        radius: message-passing graph radius in metres; ``None`` = fully connected.
        hidden: embedding width. epochs, lr, batch_size: optimisation (Adam).
        select_checkpoint: keep the epoch that scores best on validation (else the last epoch).
        select_by: what "best on validation" means for the checkpoint: ``f1`` (the mean of F1@2/3
            and F1@1 at the best threshold) or ``loss`` (the lowest training loss on the validation
            pairs, a smooth score that does not depend on a threshold). The threshold is chosen by
            validation F1 either way.
        weight_decay: Adam weight decay.
        jitter: augmentation strength (1.0: scale +-10 %, orientation noise sigma 0.1 rad).
        min_steps: at least this many optimiser steps (more epochs on small training sets).
        ema: decay of an exponential moving average of the weights, used for validation and as the
            trained model (0 = off: the weights of the chosen epoch).
        members: networks trained with different seeds (each with its own checkpoint choice) and
            merged into one network of ``members`` times the width whose logit is the mean of theirs
            (``ensemble``); the threshold is then chosen for the merged network. 1 = one network.
        threshold_window: validation F1 is averaged over this many neighbouring thresholds of the
            grid on each side before the best threshold (and checkpoint) is taken; 0 = the single
            best threshold.
        triplet_hidden: width of the third-person pair context (``model.TripletContext``): for each
            pair, how the people within the radius of both its ends look from each end, given to the
            decoder beside the pair features; 0 = off (the decoder sees the pair and its two embeddings only).
    """

    encoding: str = "raw"
    decoder_pairs: bool = False
    symmetric: bool = False
    loss: str = "bce"
    threshold: float | None = 0.5
    grouping: str = "components"
    augment: bool = False
    radius: float | None = None
    hidden: int = 20
    epochs: int = 100
    lr: float = 0.01
    batch_size: int = 16
    select_checkpoint: bool = False
    select_by: str = "f1"
    weight_decay: float = 0.0
    jitter: float = 1.0
    min_steps: int = 0
    ema: float = 0.0
    members: int = 1
    threshold_window: int = 0
    triplet_hidden: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GrowlConfig:
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown GROWL configuration keys: {', '.join(sorted(unknown))}")
        return cls(**d)


PAPER = GrowlConfig()

# One network of ``best``; ``best`` itself merges three of them (``members``) so that the result depends
# less on the training seed (the seed-stability target; docs/RESULTS.md, growl-variants).
BEST_SINGLE = GrowlConfig(
    encoding="invariant",
    decoder_pairs=True,
    symmetric=True,
    loss="balanced",
    threshold=None,
    grouping="average",
    augment=True,
    radius=3.0,
    hidden=32,
    epochs=40,
    lr=0.005,
    batch_size=16,
    select_checkpoint=True,
    min_steps=1500,
)

BEST = replace(BEST_SINGLE, members=3)

# name -> (row label, configuration): the paper's ablations and each ``best`` improvement switched off.
# Every name is also a configuration (``--set config=NAME``), so each ablation row has a command.
ABLATIONS: dict[str, tuple[str, GrowlConfig]] = {
    "paper": ("GROWL paper", PAPER),
    "paper-noori": ("GROWL-O (paper, no orientation)", replace(PAPER, encoding="raw-noori")),
    "paper-positives": ("GROWL paper, no negative injection", replace(PAPER, loss="positives")),
    "best": ("GROWL best", BEST),
    "best-raw": ("best - invariant inputs (raw x, y, theta)", replace(BEST, encoding="raw")),
    "best-nopairs": ("best - pair features in decoder", replace(BEST, decoder_pairs=False)),
    "best-asymmetric": ("best - symmetric decoder", replace(BEST, symmetric=False)),
    "best-bce": ("best - class-balanced loss (plain BCE)", replace(BEST, loss="bce")),
    "best-thr05": ("best - validation threshold (0.5)", replace(BEST, threshold=0.5)),
    "best-components": ("best - average linkage (components)", replace(BEST, grouping="components")),
    "best-noaugment": ("best - augmentation", replace(BEST, augment=False)),
    "best-fullgraph": ("best - 3 m radius graph (fully connected)", replace(BEST, radius=None)),
    "best-single": ("best - seed ensemble (one network)", BEST_SINGLE),
}

# name -> (row label, configuration): candidate changes to ``best`` under study, each with its own
# section in docs/RESULTS.md; not ablations (they add something to ``best`` rather than remove it).
VARIANTS: dict[str, tuple[str, GrowlConfig]] = {
    "best-lossckpt": ("best + checkpoint by validation loss", replace(BEST, select_by="loss")),
    "best-thrsmooth": ("best + validation F1 smoothed over thresholds +-0.1", replace(BEST, threshold_window=2)),
    "best-single-triplets": ("best-single + third-person pair context", replace(BEST_SINGLE, triplet_hidden=16)),
    "best-single-ema": ("best-single + weight EMA (decay 0.99)", replace(BEST_SINGLE, ema=0.99)),
    "best-single-lossckpt": ("best-single + checkpoint by validation loss", replace(BEST_SINGLE, select_by="loss")),
}

CONFIGS: dict[str, GrowlConfig] = {name: cfg for name, (_, cfg) in {**ABLATIONS, **VARIANTS}.items()}


def get_config(name: str) -> GrowlConfig:
    if name not in CONFIGS:
        raise ValueError(f"unknown GROWL configuration '{name}' (known: {', '.join(CONFIGS)})")
    return CONFIGS[name]

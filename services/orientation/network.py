"""The biternion CNN for body orientation from a depth crop, and its von Mises loss.

A biternion is the unit vector (cos phi, sin phi): regressing it avoids the wrap-around of an
angle at +-180 deg (Beyer et al., 2015). The loss ``1 - exp(kappa (cos(delta) - 1))`` is the von
Mises negative log-likelihood up to scale; ``cos(delta)`` is the dot product of predicted and true
biternions (Lewandowski et al., 2019, use kappa = 1).
"""

from __future__ import annotations

import torch
from torch import nn


class BiternionNet(nn.Module):
    """Small CNN: (n, 2, 126, 48) depth input -> (n, 2) unit biternions.

    conv3x3/2 (2->16) -> pool -> conv 16->32 -> pool -> conv 32->64 -> pool -> conv 64->64
    -> flatten (64*7*3) -> dropout -> FC 128 -> dropout -> FC 2 -> L2-normalise. About 233k
    parameters; fast on a CPU (strided first layer, small maps).
    """

    def __init__(
        self, in_channels: int = 2, width: int = 16, hidden: int = 128, dropout: tuple[float, float] = (0.3, 0.2)
    ) -> None:
        super().__init__()

        def block(cin: int, cout: int, stride: int = 1) -> list[nn.Module]:
            return [nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)]

        w = width
        self.features = nn.Sequential(
            *block(in_channels, w, 2),
            nn.MaxPool2d(2),
            *block(w, 2 * w),
            nn.MaxPool2d(2),
            *block(2 * w, 4 * w),
            nn.MaxPool2d(2),
            *block(4 * w, 4 * w),
        )
        self.head = nn.Sequential(
            nn.Flatten(),
            nn.Dropout(dropout[0]),
            nn.Linear(4 * w * 7 * 3, hidden),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout[1]),
            nn.Linear(hidden, 2),
        )

    def raw(self, x: torch.Tensor) -> torch.Tensor:
        """Unnormalised 2-vectors (n, 2); their norm is a rough confidence."""
        return self.head(self.features(x))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.normalize(self.raw(x), dim=1, eps=1e-6)


def von_mises_loss(pred: torch.Tensor, target: torch.Tensor, kappa: float = 1.0) -> torch.Tensor:
    """Mean ``1 - exp(kappa (cos delta - 1))`` over biternions pred, target (n, 2)."""
    cos_delta = (pred * target).sum(dim=1)
    return (1.0 - torch.exp(kappa * (cos_delta - 1.0))).mean()


def biternion(angles: torch.Tensor) -> torch.Tensor:
    """Angles (n,) radians -> biternions (n, 2)."""
    return torch.stack([torch.cos(angles), torch.sin(angles)], dim=1)


def angle(biternions: torch.Tensor) -> torch.Tensor:
    """Biternions (n, 2) -> angles (n,) radians in (-pi, pi]."""
    return torch.atan2(biternions[:, 1], biternions[:, 0])


class BiternionEnsemble(nn.Module):
    """Several ``BiternionNet`` members on the same input: (n, 2, 126, 48) -> (n, 2) unit biternions,
    the renormalised mean of the members' unit biternions (a circular mean of their angles).

    Independently trained members mostly disagree where one of them flips front and back; the mean
    then follows the majority or, at worst, lands between them. One graph, so one ONNX file.
    """

    def __init__(self, members: int = 2, **member_options) -> None:
        super().__init__()
        if members < 1:
            raise ValueError(f"an ensemble needs at least one member, got {members}")
        self.members = nn.ModuleList(BiternionNet(**member_options) for _ in range(members))

    def raw(self, x: torch.Tensor) -> torch.Tensor:
        """Sum of the members' unit biternions (n, 2); its norm (<= number of members) is their agreement."""
        total = self.members[0](x)
        for member in self.members[1:]:  # plain additions: cv2.dnn mis-reads a stack + reduce over members
            total = total + member(x)
        return total

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.normalize(self.raw(x), dim=1, eps=1e-6)

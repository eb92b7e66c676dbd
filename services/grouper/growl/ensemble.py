"""Several trained GROWL networks as one: the mean of their logits, computed by a single wider network.

Every layer of ``GROWLNet`` is linear per member up to element-wise ReLUs, so ``K`` members of width
``H`` (edge code width ``C``) are exactly one network of width ``K*H`` (``K*C``) whose weight matrices
are block diagonal (members never see each other's features), whose shared inputs (node and pair
features) are read by every block, and whose output layer averages the ``K`` logits. Inference then
needs no loop over members: one pass over wider matrices, where the per-call overhead that dominates
small frames is paid once.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import torch
from torch import nn

from services.grouper.growl.model import GROWLNet, PairDecoder, SAGEMean

_Part = TypeVar("_Part", bound=nn.Module)


def _member_part(part: _Part | None, what: str) -> _Part:
    """A member's optional ``part`` that the target has: every member must have it too."""
    if part is None:
        raise ValueError(f"merge_members: the target has {what} but a member has none (build both from one configuration)")
    return part


def _stack_rows(layers: Sequence[nn.Linear], target: nn.Linear) -> None:
    """Members read the same input: their output rows are stacked."""
    target.weight.copy_(torch.cat([layer.weight for layer in layers], dim=0))
    if target.bias is not None:
        target.bias.copy_(torch.cat([layer.bias for layer in layers], dim=0))


def _block_diagonal(layers: Sequence[nn.Linear], target: nn.Linear) -> None:
    """Each member reads only its own block of the input."""
    target.weight.copy_(torch.block_diag(*[layer.weight for layer in layers]))
    if target.bias is not None:
        target.bias.copy_(torch.cat([layer.bias for layer in layers], dim=0))


def _merge_sage(members: Sequence[SAGEMean], target: SAGEMean, shared_input: bool) -> None:
    """``shared_input``: the layer's node input is the same for every member (layer 1: the node
    features); otherwise it is the members' concatenated embeddings (layer 2)."""
    (_stack_rows if shared_input else _block_diagonal)([m.self_linear for m in members], target.self_linear)
    in_dim = members[0].self_linear.in_features
    # neighbour input = [mean of neighbours' node input ; mean edge code]: split each member's matrix
    node_part = [m.neigh_linear.weight[:, :in_dim] for m in members]
    rows = torch.cat(node_part, dim=0) if shared_input else torch.block_diag(*node_part)
    if target.edge_linear is not None:
        _stack_rows([_member_part(m.edge_linear, "an edge layer") for m in members], target.edge_linear)
        rows = torch.cat([rows, torch.block_diag(*[m.neigh_linear.weight[:, in_dim:] for m in members])], dim=1)
    target.neigh_linear.weight.copy_(rows)


def _merge_decoder(members: Sequence[PairDecoder], target: PairDecoder, context: int = 0) -> None:
    """``context``: width of each member's own third-person pair code (``TripletContext``, mean then
    max halves), appended after the shared pair features in the decoder's pair input."""
    _block_diagonal([m.first for m in members], target.first)
    _block_diagonal([m.second for m in members], target.second)
    if target.pair is not None:  # the pair layer has no bias
        pair_layers = [_member_part(m.pair, "a decoder pair layer") for m in members]
        shared = pair_layers[0].in_features - 2 * context
        # columns: [shared pair features, rows stacked | K mean blocks | K max blocks, each member's own]
        # (with no context the blocks are empty and this is plain row stacking)
        blocks = [
            torch.block_diag(*[p.weight[:, shared + h * context : shared + (h + 1) * context] for p in pair_layers])
            for h in (0, 1)
        ]
        target.pair.weight.copy_(torch.cat([torch.cat([p.weight[:, :shared] for p in pair_layers], dim=0), *blocks], dim=1))
    k = len(members)
    target.out.weight.copy_(torch.cat([m.out.weight for m in members], dim=1) / k)
    target.out.bias.copy_(torch.stack([m.out.bias for m in members]).mean(0))


@torch.no_grad()
def merge_members(members: Sequence[GROWLNet], target: GROWLNet) -> GROWLNet:
    """Write into ``target`` (built for ``len(members)`` times the members' widths, e.g. by
    ``inference.build_net`` of the configuration with ``members=K``) the network whose logits are the
    mean of the members' logits; returns ``target`` in eval mode.

    Shapes: members each with embedding width ``H`` and edge code ``C``; target ``K*H`` and ``K*C``.
    """
    if not members:
        raise ValueError("merge_members needs at least one network")
    _merge_sage([m.layer1 for m in members], target.layer1, shared_input=True)
    _merge_sage([m.layer2 for m in members], target.layer2, shared_input=False)
    context = 0
    if target.triplets is not None:
        member_triplets = [_member_part(m.triplets, "third-person pair context") for m in members]
        _stack_rows([t.seen_by_i for t in member_triplets], target.triplets.seen_by_i)
        _stack_rows([t.seen_by_j for t in member_triplets], target.triplets.seen_by_j)
        context = member_triplets[0].hidden
    _merge_decoder([m.decoder for m in members], target.decoder, context)
    return target.eval()

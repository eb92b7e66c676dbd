"""The GROWL network: two GraphSAGE-mean layers over the frame's people and a pair decoder.

Dense and batched for training: a batch of ``B`` frames padded to ``N`` people, a ``(B, N, N)``
adjacency (built from observables, see ``features``) and optional ``(B, N, N, E)`` ordered-pair
features; no graph library is needed. Inference on large crowds uses the same weights in edge-list
form (``forward_pairs``: messages over the radius graph's edges, logits only for listed candidate
pairs), which scales with the number of nearby pairs instead of ``N^2``.
"""

from __future__ import annotations

import torch
from torch import nn

from services.grouper.growl.features import TripletIndex


class SAGEMean(nn.Module):
    """GraphSAGE layer with the mean aggregator (Hamilton et al. 2017), optionally edge-conditioned.

    .. math::
        h_i' = W_{self} h_i + W_{neigh} \\frac{1}{|N(i)|} \\sum_{j \\in N(i)} [h_j \\,;\\, \\psi(e_{ij})] + b

    with :math:`\\psi(e) = \\mathrm{ReLU}(W_e e)` when ``edge_dim > 0`` (the neighbour's position and
    heading as seen by i) and the neighbour term 0 for a node without neighbours.

    Args:
        in_dim: node input width ``F``.
        out_dim: output width ``H``.
        edge_dim: pair-feature width ``E``; 0 gives plain GraphSAGE-mean.
        edge_hidden: width of :math:`\\psi`.

    Shapes:
        - h: ``(B, N, F)``; adjacency: ``(B, N, N)`` (row i lists i's neighbours);
          pairs: ``(B, N, N, E)`` or ``None``.
        - output: ``(B, N, H)``.
    """

    def __init__(self, in_dim: int, out_dim: int, edge_dim: int = 0, edge_hidden: int = 16) -> None:
        super().__init__()
        self.edge_dim = edge_dim
        self.self_linear = nn.Linear(in_dim, out_dim)
        neigh_in = in_dim + (edge_hidden if edge_dim else 0)
        self.neigh_linear = nn.Linear(neigh_in, out_dim, bias=False)
        self.edge_linear = nn.Linear(edge_dim, edge_hidden) if edge_dim else None
        gain = nn.init.calculate_gain("relu")
        for lin in (self.self_linear, self.neigh_linear, self.edge_linear):
            if lin is not None:
                nn.init.xavier_uniform_(lin.weight, gain=gain)

    def forward(self, h: torch.Tensor, adjacency: torch.Tensor, pairs: torch.Tensor | None = None) -> torch.Tensor:
        degree = adjacency.sum(-1, keepdim=True).clamp(min=1.0)  # (B, N, 1)
        neigh = torch.bmm(adjacency, h) / degree  # (B, N, F)
        if self.edge_linear is not None:
            if pairs is None:
                raise ValueError("this SAGEMean layer is edge-conditioned and needs pair features")
            psi = torch.relu(self.edge_linear(pairs))  # (B, N, N, edge_hidden)
            b, n = adjacency.shape[:2]
            # sum_j A_ij psi_ij as one batched product per (frame, i): no (B, N, N, edge_hidden) temporary
            edge_sum = torch.bmm(adjacency.reshape(b * n, 1, n), psi.reshape(b * n, n, -1)).reshape(b, n, -1)
            edge_mean = edge_sum / degree  # (B, N, edge_hidden)
            neigh = torch.cat([neigh, edge_mean], dim=-1)
        return self.self_linear(h) + self.neigh_linear(neigh)

    def forward_edges(
        self,
        h: torch.Tensor,
        receivers: torch.Tensor,
        senders: torch.Tensor,
        degree: torch.Tensor,
        edge_pairs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The same layer on an edge list (inference on large, sparse graphs).

        Shapes: h ``(V, F)``; receivers, senders ``(E,)`` int64 (i = receiver aggregates from
        j = sender); degree ``(V, 1)``, each node's edge count clamped to >= 1; edge_pairs ``(E, E_dim)``
        -> ``(V, H)``. Equal to ``forward`` on the dense adjacency of the same edges.
        """
        # index_select and in-place ops: no advanced-indexing machinery, fewer large temporaries
        neigh = torch.zeros_like(h).index_add_(0, receivers, torch.index_select(h, 0, senders)).div_(degree)
        if self.edge_linear is not None:
            if edge_pairs is None:
                raise ValueError("this SAGEMean layer is edge-conditioned and needs pair features")
            psi = self.edge_linear(edge_pairs).relu_()  # (E, edge_hidden)
            edge_mean = psi.new_zeros(h.shape[0], psi.shape[1]).index_add_(0, receivers, psi).div_(degree)
            neigh = torch.cat([neigh, edge_mean], dim=-1)
        return self.self_linear(h) + self.neigh_linear(neigh)


class PairDecoder(nn.Module):
    """Two-layer MLP on a concatenated pair code -> same-group logit.

    ``s_ij = w_2^T ReLU(W_1 [h_i ; h_j ; e_ij] + b_1) + b_2``, computed without materialising the
    concatenation (``W_1 = [A B C]`` split per block). ``symmetric=True`` returns ``(s_ij + s_ji) / 2``;
    the paper's decoder is the asymmetric one.

    Shapes:
        - h: ``(B, N, H)``; pairs: ``(B, N, N, E)`` or ``None``.
        - output: logits ``(B, N, N)``.
    """

    def __init__(self, emb_dim: int, hidden: int, pair_dim: int = 0, symmetric: bool = False) -> None:
        super().__init__()
        self.first = nn.Linear(emb_dim, hidden)  # applied to h_i
        self.second = nn.Linear(emb_dim, hidden, bias=False)  # applied to h_j
        self.pair = nn.Linear(pair_dim, hidden, bias=False) if pair_dim else None
        self.out = nn.Linear(hidden, 1)
        self.symmetric = symmetric

    def _logits(self, a: torch.Tensor, b: torch.Tensor, e: torch.Tensor | None) -> torch.Tensor:
        z = a.unsqueeze(2) + b.unsqueeze(1)  # (B, N, N, hidden)
        if e is not None:
            z = z + e
        return self.out(torch.relu(z)).squeeze(-1)

    def forward(self, h: torch.Tensor, pairs: torch.Tensor | None = None) -> torch.Tensor:
        a, b = self.first(h), self.second(h)
        e = self.pair(pairs) if self.pair is not None else None
        s = self._logits(a, b, e)
        if not self.symmetric:
            return s
        # s[j, i] is the same pair scored with the roles swapped (j's embedding first, j's view of it).
        return 0.5 * (s + s.transpose(1, 2))

    def forward_pairs(
        self, h: torch.Tensor, pair_index: torch.Tensor, pairs: torch.Tensor | None = None, reverse: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Logits of listed ordered pairs only.

        Shapes: h ``(V, H)``; pair_index ``(2, P)`` int64 (i, j); pairs ``(P, E)`` or ``None``;
        reverse ``(P,)`` int64, the position of (j, i) in the list (needed when symmetric) -> ``(P,)``.
        Equal to ``forward(...)[i, j]`` on the same frame.
        """
        a, b = self.first(h), self.second(h)
        # (P, hidden) work is most of the cost: gather with index_select, accumulate in place
        z = torch.index_select(a, 0, pair_index[0])
        z.add_(torch.index_select(b, 0, pair_index[1]))
        if self.pair is not None:
            if pairs is None:
                raise ValueError("this decoder has a pair layer and needs the pair inputs (pairs=None given)")
            z.addmm_(pairs, self.pair.weight.t())  # + W_e e_ij (the pair layer has no bias)
        s = self.out(z.relu_()).squeeze(-1)
        if not self.symmetric:
            return s
        if reverse is None:
            raise ValueError("a symmetric decoder needs the reverse pair index")
        return 0.5 * (s + torch.index_select(s, 0, reverse))


class TripletContext(nn.Module):
    """What third people say about a pair: ``c_ij = [mean_k ; max_k] ReLU(W_a e_ik + W_b e_jk + b)``
    over every k near both i and j in the message graph (k as seen by i, and by j); 0 without one.

    Node embeddings summarise each end's surroundings separately; this is the one place where the
    decoder sees the *same* third person from both ends (is someone standing in their shared
    o-space, or facing one of them?). The mean says what the pair's surroundings look like on the
    whole, the max whether any single person stands somewhere telling.

    Shapes: pairs ``(B, N, N, E)``, adjacency ``(B, N, N)`` -> ``(B, N, N, 2 * hidden)``.
    """

    def __init__(self, pair_dim: int, hidden: int) -> None:
        super().__init__()
        self.seen_by_i = nn.Linear(pair_dim, hidden)
        self.seen_by_j = nn.Linear(pair_dim, hidden, bias=False)
        self.hidden = hidden

    def forward(self, pairs: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        a = self.seen_by_i(pairs)  # (B, N, N, H): [b, i, k]
        b = self.seen_by_j(pairs)  # [b, j, k]
        z = torch.relu(a.unsqueeze(2) + b.unsqueeze(1))  # (B, N, N, N, H): [b, i, j, k]
        near = adjacency > 0  # no self-loops, so k is never i or j
        w = (near.unsqueeze(2) & near.unsqueeze(1)).to(z.dtype).unsqueeze(-1)  # (B, N, N, N, 1)
        z = z * w  # z >= 0, so zeroed entries do not change the max
        mean = z.sum(3) / w.sum(3).clamp(min=1.0)
        peak = z.amax(3)
        return torch.cat([mean, peak], dim=-1)

    def forward_triplets(self, pairs: torch.Tensor, pair: torch.Tensor, ik: torch.Tensor, jk: torch.Tensor) -> torch.Tensor:
        """The same context for a pair list (``features.TripletIndex``): pairs ``(P, E)``, pair/ik/jk
        ``(T,)`` int64 -> ``(P, 2 * hidden)``. Equal to ``forward`` at those pairs."""
        # each listed pair projected once, then gathered per triplet (a pair is many triplets' (i, k))
        z = self.seen_by_i(pairs)[ik]  # (advanced indexing gathers rows faster than index_select here)
        z.add_(self.seen_by_j(pairs)[jk]).relu_()  # (T, H)
        n_pairs = pairs.shape[0]
        count = torch.bincount(pair, minlength=n_pairs).clamp(min=1).to(z.dtype).unsqueeze(-1)
        mean = z.new_zeros(n_pairs, self.hidden).index_add_(0, pair, z).div_(count)
        # z >= 0, so a zero start is the dense max over masked (zeroed) entries
        peak = z.new_zeros(n_pairs, self.hidden).scatter_reduce_(0, pair.unsqueeze(-1).expand_as(z), z, "amax")
        return torch.cat([mean, peak], dim=-1)


class GROWLNet(nn.Module):
    """Encoder (2 x ``SAGEMean``, ReLU between, none after) + ``PairDecoder``.

    Args:
        node_dim: node input width ``F``.
        hidden: embedding width ``H`` (the paper's 20); also the decoder's hidden width.
        pair_dim: width ``E`` of the pair features in the batch.
        edge_messages: condition the encoder's messages on pair features (invariant encoding).
        decoder_pairs: give the decoder the pair features (distance, bearings, effort).
        symmetric: symmetric decoder.
        edge_hidden: width of the message edge code.
        triplet_hidden: width of the third-person pair context (``TripletContext``, given to the
            decoder after the pair features); 0 = none. ``forward_pairs`` then needs the triplets.

    Shapes:
        - nodes ``(B, N, F)``, adjacency ``(B, N, N)``, pairs ``(B, N, N, E)`` -> logits ``(B, N, N)``.
    """

    def __init__(
        self,
        node_dim: int,
        hidden: int,
        pair_dim: int,
        edge_messages: bool = False,
        decoder_pairs: bool = False,
        symmetric: bool = False,
        edge_hidden: int = 16,
        triplet_hidden: int = 0,
    ) -> None:
        super().__init__()
        e = pair_dim if edge_messages else 0
        self.layer1 = SAGEMean(node_dim, hidden, e, edge_hidden)
        self.layer2 = SAGEMean(hidden, hidden, e, edge_hidden)
        self.triplets = TripletContext(pair_dim, triplet_hidden) if triplet_hidden else None
        dec_pairs = (pair_dim if decoder_pairs else 0) + 2 * triplet_hidden
        self.decoder = PairDecoder(hidden, hidden, dec_pairs, symmetric)
        self.decoder_pairs = decoder_pairs
        self.uses_pairs = edge_messages or decoder_pairs

    def embed(self, nodes: torch.Tensor, adjacency: torch.Tensor, pairs: torch.Tensor | None) -> torch.Tensor:
        """Node embeddings ``(B, N, H)``."""
        h = torch.relu(self.layer1(nodes, adjacency, pairs))
        return self.layer2(h, adjacency, pairs)

    def forward(self, nodes: torch.Tensor, adjacency: torch.Tensor, pairs: torch.Tensor | None) -> torch.Tensor:
        h = self.embed(nodes, adjacency, pairs)
        context = self.triplets(pairs, adjacency) if self.triplets is not None else None
        return self.decoder(h, self._decoder_input(pairs, context))

    def _decoder_input(self, pairs: torch.Tensor | None, context: torch.Tensor | None) -> torch.Tensor | None:
        """What the decoder's pair layer reads: the pair features (if enabled), then the context."""
        parts: list[torch.Tensor] = []
        if self.decoder_pairs:
            if pairs is None:
                raise ValueError("this network feeds its decoder the pair features (decoder_pairs): pairs=None given")
            parts.append(pairs)
        if context is not None:
            parts.append(context)
        return torch.cat(parts, dim=-1) if len(parts) > 1 else (parts[0] if parts else None)

    def forward_pairs(
        self,
        nodes: torch.Tensor,
        pair_index: torch.Tensor,
        pairs: torch.Tensor,
        reverse: torch.Tensor,
        edges: torch.Tensor,
        triplets: TripletIndex | None = None,
    ) -> torch.Tensor:
        """Logits of listed pairs only, messages over listed edges: the sparse form of ``forward``.

        Shapes: nodes ``(V, F)`` (frames stacked); pair_index ``(2, P)`` int64; pairs ``(P, E)``;
        reverse ``(P,)`` int64 (position of (j, i)); edges ``(M,)`` int64, the pairs that are
        message-passing edges (i receives from j); triplets: each pair's third people (needed with
        ``triplet_hidden``) -> logits ``(P,)``. Equal to ``forward`` on the dense batch whose adjacency
        holds exactly those edges, at the listed pairs.
        """
        receivers = torch.index_select(pair_index[0], 0, edges)
        senders = torch.index_select(pair_index[1], 0, edges)
        edge_pairs = torch.index_select(pairs, 0, edges) if self.layer1.edge_linear is not None else None
        degree = torch.bincount(receivers, minlength=nodes.shape[0]).clamp(min=1).to(nodes.dtype).unsqueeze(-1)
        h = torch.relu(self.layer1.forward_edges(nodes, receivers, senders, degree, edge_pairs))
        h = self.layer2.forward_edges(h, receivers, senders, degree, edge_pairs)
        context = None
        if self.triplets is not None:
            if triplets is None:
                raise ValueError("this network reads third-person pair context: encode_sparse(..., triplets=True)")
            context = self.triplets.forward_triplets(pairs, triplets.pair, triplets.ik, triplets.jk)
        return self.decoder.forward_pairs(h, pair_index, self._decoder_input(pairs, context), reverse)

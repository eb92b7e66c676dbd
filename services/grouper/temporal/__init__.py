"""Grouping that uses the past: a causal temporal mode for every grouping method.

``streams`` cuts a file of frames into streams (one per sequence, in file order), ``pair_filter``
keeps an exponentially filtered score per pair of tracked ids (for co-membership) and
``switching_filter`` a switching-state filtered link probability (for GROWL), ``frame_scores`` says what a method's
per-frame pair score and grouping step are, ``stream`` runs one method over one stream, and
``selection`` chooses the filter factor on validation streams only. The evaluation loop, the
``predict`` command and the grouper service all use ``TemporalGrouping`` from ``stream``.
"""

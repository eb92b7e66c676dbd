"""Baseline grouping methods compared with GROWL: GCFF, REFORM, proximity and one-group."""

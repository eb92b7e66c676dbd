"""Figures for the grouper, drawn with OpenCV."""

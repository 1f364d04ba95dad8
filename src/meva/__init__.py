"""meva: a reproducible experiment and ablation suite for MEVA (ACCV 2020) and VIBE.

Layers, each importing only from those to its left:
geometry → motion → video → models → evaluation → training → store / export → report.
"""

__version__ = "0.1.0"

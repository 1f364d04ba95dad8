"""Geometry: rotation conversions, joint sets and the SMPL-format body model (LBS)."""

"""Placeholder replaced by the body-model work (see pipeline._stage_body)."""

"""The controller's math, one concept per module (no Drake)."""

"""A module with no deformer."""

ANSWER = 42

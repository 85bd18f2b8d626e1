"""Measurement-pose planning: candidates, observability, convex relaxation, DETMAX."""

"""Trajectory sets: metrics, exact nearest search, de-duplication, samplers, set artifacts."""

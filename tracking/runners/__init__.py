"""Batch runners: precomputed detections of a dataset layout -> tracker -> result files."""

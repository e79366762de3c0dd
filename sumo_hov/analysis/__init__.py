"""Metrics, statistics, events, trajectories, plots and pictures."""

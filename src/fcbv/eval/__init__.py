"""Evaluation: feature correspondence, policy rollouts and their metrics, tables and plots."""

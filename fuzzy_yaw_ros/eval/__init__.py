"""Evaluation: the split protocol, baselines, benchmark tables and figures."""

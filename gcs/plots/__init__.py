"""Figures drawn from the results the CLI computes (Agg only; no pyplot state)."""

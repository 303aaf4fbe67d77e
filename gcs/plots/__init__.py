"""Figures drawn from the results the CLI computes (Agg only; no pyplot state)."""

__all__ = ["distance_text"]


def distance_text(metres: float) -> str:
    """A distance for a label: centimetres under a metre, else metres ("25.3 m", not
    "2531.0 cm")."""
    return f"{100 * metres:.1f} cm" if metres < 1.0 else f"{metres:.1f} m"

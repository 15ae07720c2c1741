"""Gymnasium environments built on the free-swimmer simulations (work in progress: fields)."""

"""EXPLORE, TRANSFER and REUSE (paper Algorithms 1-3)."""

"""T-S fuzzy identification of the driving forces (paper Sect. 3)."""

__all__: list[str] = []

"""The batched closed-loop simulation engine shared by verify and sweep."""

__all__: list[str] = []

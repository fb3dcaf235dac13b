"""Small helpers for what people read."""

from __future__ import annotations


def plural(n: int, word: str) -> str:
    """`1 frame`, `2 frames`, `1,200 frames`."""
    return f"{n:,} {word}" + ("" if n == 1 else "s")

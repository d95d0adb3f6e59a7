"""Helpers for asserting on command output."""

from __future__ import annotations


def flat(text: object) -> str:
    """Undo rich's line wrapping and the indentation of multi-line messages."""
    return " ".join(str(text).split())

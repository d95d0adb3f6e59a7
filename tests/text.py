"""Helpers for asserting on command output."""

from __future__ import annotations


def flat(text: object) -> str:
    """Undo rich's line wrapping and the indentation of multi-line messages."""
    return " ".join(str(text).split())


#: A YAML "billion laughs": each level nine aliases of the one before (9^7 values).
YAML_ALIAS_BOMB = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdef", "bcdefg", strict=True)
)

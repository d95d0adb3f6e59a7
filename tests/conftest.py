"""Fixtures shared by the command-line tests."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner


@pytest.fixture(scope="session")
def runner():
    """A CLI runner with a wide terminal: rich would otherwise wrap tables and
    messages at 80 columns."""
    return CliRunner(env={"COLUMNS": "400"})

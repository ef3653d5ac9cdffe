"""What every study result offers its presenters: its numbers and its text.

A study is one function returning a frozen result (STYLE: "the CLI and the report only present
results"). The CLI (:func:`pusupu.cli` ``_present``) and the report read a result through this
protocol only: ``to_dict()`` for ``--json`` and ``results.json``, ``table()`` for the terminal
and the report's tables. Its figures are drawn a layer higher, by the one function of
:mod:`pusupu.report.figures` that draws that study's files (a study knows no matplotlib).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Study(Protocol):
    """A study result: JSON-friendly numbers and a plain-text table of them."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (strict JSON once written by :func:`pusupu.io.dumps`)."""
        ...

    def table(self) -> str:
        """The result as text: a Markdown table, with any lines a reader needs around it."""
        ...

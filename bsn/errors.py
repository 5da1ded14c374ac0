"""Problems found in user input, each tied to a place in a file.

Every layer (YAML loading, the schema, resolution against the robot) reports
`Problem`s instead of raising bare exceptions, so `bsn validate` can print all of
them at once as ``FILE:LINE:COL: path.to.field: message``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input file. Lines and columns are 1-based."""

    file: str
    line: int
    col: int
    path: str  # dotted field path such as "tactics[2].parents[0]"; "" for the whole file
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}:{self.col}"
        return f"{where}: {self.path}: {self.message}" if self.path else f"{where}: {self.message}"


class BsnError(Exception):
    """The base of every error bsn reports to a person as a message: the CLI catches this class and
    prints it in one line, so an exception of Python's own (a bug) still shows its traceback."""


class SpecError(BsnError):
    """Raised with every problem found; the CLI prints them and exits 1."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class RobotModelError(BsnError):
    """A robot model (MJCF, URDF, env) could not be loaded; the message names the file."""


class UsageError(BsnError, ValueError):
    """An argument a function or command does not take (a format, a folder), said in words."""


def format_path(parts: tuple) -> str:
    """('tactics', 2, 'parents', 0) -> 'tactics[2].parents[0]'."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out

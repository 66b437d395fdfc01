"""What the tests expect of the command line's stderr on bad input."""

from __future__ import annotations


def one_line(stderr: str, start: str = "swarmband: error: ") -> str:
    """The one line of stderr, starting with ``start`` (by default a bad-input error's
    ``swarmband: error: ``), with no traceback."""
    assert "Traceback" not in stderr, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(start), lines[0]
    return lines[0]

"""What the tests expect of the command line's stderr on bad input."""

from __future__ import annotations


def one_line(stderr: str) -> str:
    """The one line of a bad-input error (``swarmband: error: ...``), with no traceback."""
    assert "Traceback" not in stderr, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("swarmband: error: "), lines[0]
    return lines[0]

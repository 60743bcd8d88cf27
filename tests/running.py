"""Running the ``linkage`` command line inside the test process."""

from __future__ import annotations

from linkage.cli import main


def in_process(capsys, *argv):
    """``(status, stdout, stderr)`` of ``linkage ARGV...`` run by :func:`linkage.cli.main` in this process."""
    try:
        status = main(list(argv))
    except SystemExit as exc:
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err

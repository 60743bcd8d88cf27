"""``python -m linkage.symbolic [--regenerate | --check | --latex MODEL]``."""

from __future__ import annotations

import argparse

from ..codegen import report
from . import generate
from .derive import model
from .spec import PARAMETERS

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Run the command; returns its exit status (``--check``: 1 if the generated module is stale)."""
    parser = argparse.ArgumentParser(prog="python -m linkage.symbolic",
                                     description="Symbolic single-pivot and four-bar kernels.")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--regenerate", action="store_true", help="rewrite linkage/symbolic/_generated_kernels.py")
    group.add_argument("--check", action="store_true",
                       help="exit 1 if the generated module does not give the numbers of the derivation")
    group.add_argument("--latex", choices=sorted(PARAMETERS), help="print a model's LaTeX")
    args = parser.parse_args(argv)
    if args.regenerate:
        print(generate.regenerate())
        return 0
    if args.check:
        return report(generate.check())
    for key, text in model(args.latex).latex().items():
        print(f"% {key}\n{text}\n")
    return 0

"""``python -m linkage.symbolic``: print, check or regenerate the symbolic kernels."""

import sys

from .cli import main

sys.exit(main())

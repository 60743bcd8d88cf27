"""``python -m linkage.symbolic``: print, check or regenerate the symbolic kernels."""

import sys

from . import main

sys.exit(main())

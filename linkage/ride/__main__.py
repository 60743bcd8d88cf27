"""``python -m linkage.ride [--regenerate | --check | --print MATRIX]``: the model's generated code."""

import sys

from .generate import main

sys.exit(main())

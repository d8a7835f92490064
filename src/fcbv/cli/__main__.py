"""``python -m fcbv.cli``: the ``fcbv`` command."""

import sys

from fcbv.cli import main

sys.exit(main())

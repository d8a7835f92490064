"""``python -m fcbv`` is the ``fcbv`` command."""

import sys

from fcbv.cli import main

sys.exit(main())

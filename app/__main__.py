"""`python -m symnav.app …` runs the `symnav` command line."""

import sys

from symnav.app.cli import main

sys.exit(main())

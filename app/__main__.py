"""`python -m symnav.app …` runs the `symnav` command line."""

import sys

from symnav.app.entry import main

sys.exit(main())

import sys

from nope_pl.cli import main

sys.exit(main())

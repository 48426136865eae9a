import sys

from fab.cli import main

sys.exit(main())

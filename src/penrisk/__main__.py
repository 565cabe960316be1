import sys

from penrisk.cli import main

sys.exit(main())

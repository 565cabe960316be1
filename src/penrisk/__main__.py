import sys

from penrisk.cli import console

sys.exit(console())

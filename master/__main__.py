"""python -m master ... (same as the ``master`` console script)."""
import sys

from master.cli.main import main

sys.exit(main())

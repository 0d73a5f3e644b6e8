import sys

from gaitevo.cli import main

sys.exit(main())

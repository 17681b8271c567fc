import sys

from ftmanip.cli import main

sys.exit(main())
